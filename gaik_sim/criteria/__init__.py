"""The criteria a cycle is scored by: the paper's equations (paper.py) and the electrical energy
model (electrical.py)."""
