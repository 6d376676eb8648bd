"""Test-wide setup.

MuJoCo picks its OpenGL backend when `mujoco` is first imported, so the headless EGL backend
must be chosen here, before any test module imports it (a per-file setdefault is too late once
another module has imported mujoco, and rendering then fails with "gladLoadGL error").
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
