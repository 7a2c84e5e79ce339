"""Where gaik-sim runs things in parallel: the population executors (executors.py)."""
