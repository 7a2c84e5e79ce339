"""Recording a simulated cycle to MCAP for Foxglove, and reading it back (mcap.py)."""
