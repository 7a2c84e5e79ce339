"""Long-running drivers behind the commands: optimisation runs (optimize.py), sweeps (sweep.py) and
bound runs (bound.py)."""
