"""MuJoCo validation (the only package that imports mujoco and coacd)."""
