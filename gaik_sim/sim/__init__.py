"""The MuJoCo simulation of a cycle (cycle.py), its batch evaluator (batch.py), inverse dynamics
(dynamics.py) and the sampled trace (trace.py)."""
