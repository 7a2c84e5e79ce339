"""Command-line entry points, one module per command; `common` holds the shared error handling."""

import os

# No command renders with MuJoCo: without a GL backend to probe (glfw), importing mujoco takes some 0.25 s
# less in each command and in each of its spawned worker processes, which inherit this.
os.environ.setdefault("MUJOCO_GL", "disable")
