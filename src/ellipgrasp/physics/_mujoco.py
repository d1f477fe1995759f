"""MuJoCo, imported without its rendering: ``MUJOCO_GL=disable`` unless the user chose a backend, so
that no windowing library (glfw) is loaded and no display is needed for a physics check."""

import os

os.environ.setdefault("MUJOCO_GL", "disable")

import mujoco  # noqa: E402

__all__ = ["mujoco"]
