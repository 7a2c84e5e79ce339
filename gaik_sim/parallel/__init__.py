"""Where gaik-sim runs things in parallel: population executors (executors.py), the batch
evaluator's worker processes (pool.py) and whole tasks on a backend (tasks.py)."""
