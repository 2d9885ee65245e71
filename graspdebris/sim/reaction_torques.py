"""The agents' attitude torques with the pads' contact reaction cancelled, in one pass over the
agents (the Python path of sim/control_kernels.py's ``torques_with_reaction`` and of
sim/attitude_kernels.py; FormationController.attitude_torques)."""

from __future__ import annotations

from itertools import repeat

import numpy as np

from .control import Gains, vee_error


def agent_torques_with_reaction(R_a, w_a, R_d, w_d, Q, inertia_a: float, g: Gains, lever: float, thrust: np.ndarray,
                           less, touched: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) world torques: sim/control.py's ``agent_torques`` (tracking R_d Q_i) plus the
    feedforward that cancels the torque of each pad's contact reaction about its agent's centre,
    (lever R_a e_z) x (thrust - less), on the rows where ``touched`` (every row when None); less:
    (3,), (n, 3) or 0.0, the part of the thrust that is no pad's reaction.

    The matrix products as in ``agent_torques``, the rest in one pass over the agents in floats:
    bit for bit ``agent_torques(...) + np.where(touched[:, None], cross(R_a[:, :, 2] * lever,
    thrust - less), 0.0)`` (cross's component formula; numpy's elementwise operations are the
    float ones), without its dozen numpy calls on a few rows."""
    e = vee_error(R_d @ Q, R_a)
    kp, kd = inertia_a * g.kp_att, inertia_a * g.kd_att
    wdx, wdy, wdz = w_d.tolist()
    less = np.asarray(less, float)
    if less.ndim == 2:
        less_rows = less.tolist()
    else:
        less_rows = repeat(tuple(less.tolist()) if less.ndim == 1 else (float(less),) * 3)
    mask = repeat(True) if touched is None else touched.tolist()
    out = []
    for (ex, ey, ez), (wx, wy, wz), (r0, r1, r2), (tx, ty, tz), (lx, ly, lz), on in zip(
            e.tolist(), w_a.tolist(), R_a.tolist(), thrust.tolist(), less_rows, mask):
        qx, qy, qz = kp * ex - kd * (wx - wdx), kp * ey - kd * (wy - wdy), kp * ez - kd * (wz - wdz)
        if on:
            ax, ay, az = r0[2] * lever, r1[2] * lever, r2[2] * lever
            bx, by, bz = tx - lx, ty - ly, tz - lz
            out.append((qx + (ay * bz - az * by), qy + (az * bx - ax * bz), qz + (ax * by - ay * bx)))
        else:
            out.append((qx + 0.0, qy + 0.0, qz + 0.0))
    return np.array(out, float).reshape(-1, 3)
