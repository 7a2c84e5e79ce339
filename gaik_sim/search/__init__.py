"""Search algorithms: the paper's GA (ga.py) and the exact-positioning search (exact.py) with its
relaxation (relaxation.py) and refinement (refine.py)."""
