"""The robot model: its data file (robot.py), the parameter sets of the uncertainty bands
(parameters.py) and the generated MJCF (mjcf.py)."""
