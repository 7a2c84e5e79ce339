"""Kinematics of the arm: forward (forward.py), inverse (inverse.py) and the compiled GA kernel (compiled.py)."""
