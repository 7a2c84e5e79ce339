"""Optimisation problems, apart from the algorithms: the analytic paper and exact formulations
(analytic.py) and the simulation-in-the-loop objectives (in_loop.py)."""
