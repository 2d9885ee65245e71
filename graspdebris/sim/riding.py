"""The acceleration of points riding on a turning debris (the controller's feedforward for agents
on a tumbling or spun-up debris: :meth:`FormationController._rider_accel`)."""

from __future__ import annotations

import numpy as np


def rider_accel(R_d, w, inertia_b, inertia_inv, tau_b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """(n, 3) world: the acceleration of points r (n, 3) from the debris centre, world, riding
    on the turning debris (attitude R_d, rate w world, inertia (3, 3) body and its inverse),
    alpha x r + w x (w x r), alpha from the torque tau_b (body) the contacts give (Euler's
    equations)."""
    w_b = w @ R_d
    Iw = inertia_b @ w_b
    x, y, z = w_b.tolist()
    X, Y, Z = Iw.tolist()
    ax, ay, az = (R_d @ (inertia_inv @ (tau_b - np.array([y * Z - z * Y, z * X - x * Z, x * Y - y * X])))).tolist()
    wx, wy, wz = w.tolist()
    ww = wx * wx + wy * wy + wz * wz
    # alpha x r + w (w . r) - r |w|^2 = r @ M^T, M = [alpha]x + w w^T - |w|^2 I (one product for all n)
    M = np.array([[wx * wx - ww, wx * wy - az, wx * wz + ay],
                  [wy * wx + az, wy * wy - ww, wy * wz - ax],
                  [wz * wx - ay, wz * wy + ax, wz * wz - ww]])
    return r @ M.T
