"""Point-to-point motions between a cycle's configurations: ruckig's jerk-limited ones
(jerk_limited.py) and torque-limited time-optimal ones (torque_limited.py)."""
