"""One instant of the formation's motion: the debris, the agents and their pads (a typed snapshot).

:class:`Kinematics` is what the stepper reads from MuJoCo at each control tick (the truth) and
what a :class:`~graspdebris.sim.sensing.Sensing` model turns into what the controller believes.
World frame (the Hill frame: x radial, y along track, z orbit normal) unless a name ends in
``_body`` (debris body frame). Metres, m/s, rad/s.

It also reads as a mapping under the short keys of the earlier dict state (``st["R_d"]``,
``st["pad_b"]``, ...: see ``LEGACY_KEYS``), which the per-tick hooks and tests use.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .control import skew

# earlier dict key -> attribute
LEGACY_KEYS = {
    "R_d": "debris_rotation", "p_d": "debris_position", "v_d": "debris_velocity", "w_d": "debris_rate",
    "p_a": "agent_position", "R_a": "agent_rotation", "v_a": "agent_velocity", "w_a": "agent_rate",
    "c": "pad_world", "pad_b": "pad_body", "vrel": "pad_velocity", "X": "positions", "V": "velocities",
}


@dataclass(eq=False)
class Kinematics(Mapping):
    """debris_rotation (3, 3) body -> world; debris_position, debris_velocity, debris_rate (3,);
    agent_position, agent_velocity, agent_rate (n, 3); agent_rotation (n, 3, 3); pad_world (n, 3)
    pad centres; pad_body (n, 3) the same in the debris frame (from the debris' centre); pad_velocity
    (n, 3) each pad's velocity relative to the debris point under it; positions (n + 1, 3) and
    velocities (n + 1, 6) (MuJoCo qvel rows: linear world, angular body) of [debris, agents...];
    cw (n + 1, 3) their Clohessy-Wiltshire pseudo-accelerations, filled in by the stepper."""

    debris_rotation: np.ndarray
    debris_position: np.ndarray
    debris_velocity: np.ndarray
    debris_rate: np.ndarray
    agent_position: np.ndarray
    agent_rotation: np.ndarray
    agent_velocity: np.ndarray
    agent_rate: np.ndarray
    pad_world: np.ndarray
    pad_body: np.ndarray
    pad_velocity: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    cw: np.ndarray | None = field(default=None)

    def __getitem__(self, key: str):
        try:
            return getattr(self, LEGACY_KEYS[key])
        except KeyError:
            raise KeyError(key) from None

    def __iter__(self):
        return iter(LEGACY_KEYS)

    def __len__(self) -> int:
        return len(LEGACY_KEYS)


def read_kinematics(positions: np.ndarray, rotations: np.ndarray, velocities: np.ndarray,
                    pad_offset: float, cw: tuple[float, float, float, float] | None = None) -> Kinematics:
    """Kinematics from copies of MuJoCo's rows of [debris, agents...]: positions (n + 1, 3), rotations
    (n + 1, 3, 3), velocities (n + 1, 6); ``pad_offset`` (m) from an agent's centre to its pad
    centre along the agent's +z. ``cw``: the CW maps' :func:`cw_coefficients`; given, the
    snapshot's ``cw`` is filled in."""
    rates = (rotations @ velocities[:, 3:, None])[:, :, 0]  # angular velocities, world
    R_d, p_d, v_d, w_d = rotations[0], positions[0], velocities[0, :3], rates[0]
    R_a, p_a, v_a, w_a = rotations[1:], positions[1:], velocities[1:, :3], rates[1:]
    # per agent in floats (a few agents: numpy's per-call overhead is most of the time), the same
    # operations in the same order as the row arrays': pad = p_a + R_a e_z pad_offset, rel = pad - p_d,
    # v_a + (w_a x arm) - v_d with w_a x arm = R_a (w_body x e_z) pad_offset = pad_offset (R_a e_x
    # w_body,y - R_a e_y w_body,x); then less the debris' rotation's velocity at rel
    p_rows, v_rows, r_rows = positions.tolist(), velocities.tolist(), rotations.tolist()
    (px, py, pz), (vx, vy, vz, _, _, _) = p_rows[0], v_rows[0]
    pad, rel, moving = [], [], []  # flat: x, y, z of each agent's in turn
    for (r0, r1, r2), (ax, ay, az), (ux, uy, uz, wbx, wby, _) in zip(r_rows[1:], p_rows[1:], v_rows[1:]):
        cx, cy, cz = ax + r0[2] * pad_offset, ay + r1[2] * pad_offset, az + r2[2] * pad_offset
        pad += (cx, cy, cz)
        rel += (cx - px, cy - py, cz - pz)
        moving += (ux + (r0[0] * wby - r0[1] * wbx) * pad_offset - vx,
                   uy + (r1[0] * wby - r1[1] * wbx) * pad_offset - vy,
                   uz + (r2[0] * wby - r2[1] * wbx) * pad_offset - vz)
    n = len(pad) // 3
    values = pad + rel + moving
    if cw is not None:
        values += cw_rows(p_rows, v_rows, cw)
    # one array for all (fromiter: the cheapest from floats): pad, rel, vrel (and cw) are its row
    # blocks, C-contiguous views
    block = np.fromiter(values, float, len(values)).reshape(-1, 3)
    pad, rel, vrel = block[:n], block[n : 2 * n], block[2 * n : 3 * n]
    vrel -= rel @ _skew(w_d).T
    kin = Kinematics(R_d, p_d, v_d, w_d, p_a, R_a, v_a, w_a, pad, rel @ R_d, vrel, positions, velocities)
    if cw is not None:
        kin.cw = block[3 * n :]
    return kin


def read_kinematics_compiled(block_kernel, positions: np.ndarray, rotations: np.ndarray, velocities: np.ndarray,
                             params: np.ndarray, cw: bool = True) -> Kinematics:
    """:func:`read_kinematics` bit for bit, its float loop compiled: ``block_kernel`` is
    ``compiled(kinematics_kernels.truth_block)``, ``params`` (5,) (pad_offset, *cw_coefficients) and
    ``cw``: the snapshot's ``cw`` filled in. The same numpy products on arrays of the same layout
    (one fresh block, its row views; a fresh (3, 3) skew matrix, transposed)."""
    rates = (rotations @ velocities[:, 3:, None])[:, :, 0]  # angular velocities, world
    n = len(positions) - 1
    block = np.empty((4 * n + 1 if cw else 3 * n, 3))
    skew_d = np.empty((3, 3))
    block_kernel(positions, rotations, velocities, rates, params, block, skew_d)
    pad, rel, vrel = block[:n], block[n : 2 * n], block[2 * n : 3 * n]
    vrel -= rel @ skew_d.T
    R_d = rotations[0]
    kin = Kinematics(R_d, positions[0], velocities[0, :3], rates[0], positions[1:], rotations[1:], velocities[1:, :3],
                     rates[1:], pad, rel @ R_d, vrel, positions, velocities)
    if cw:
        kin.cw = block[3 * n :]
    return kin


def truth_cuts(N: int) -> tuple:
    """:func:`read_truth`'s row cuts of ``kinematics_kernels.truth_read``'s buffer for N bodies."""
    n = N - 1
    return N, 4 * N, 6 * N, 7 * N, 7 * N + n, 7 * N + 2 * n, 7 * N + 3 * n, 8 * N + 3 * n, (N, 3, 3), (N, 6)


def read_truth(read_kernel, rows: tuple, params: np.ndarray, shape: tuple, cuts: tuple,
               fused: bool = False) -> Kinematics:
    """:func:`read_kinematics_compiled` of copies of ``rows`` bit for bit, all in one kernel:
    ``read_kernel`` is ``compiled(kinematics_kernels.truth_read)``, rows (xpos (N, 3), xmat (N, 9),
    qvel (N, 6)) MuJoCo's rows of [debris, agents...], ``shape`` (truth_rows(N), 3) and ``cuts``
    :func:`truth_cuts`. One fresh buffer; the snapshot's arrays are its views (the debris' and
    agents' rows views of positions, rotations, velocities and rates, as there). ``fused``: the
    kernel's products as fused multiply-adds (``kinematics_kernels.fused_truth_read``'s kernel,
    where ``truth_fused_matches`` finds them the BLAS calls' bits)."""
    buf = np.empty(shape)
    xpos, xmat, qvel = rows
    read_kernel(xpos, xmat, qvel, params, buf, fused)
    a, b, c, d, e, f, g, h, shape_r, shape_v = cuts
    positions, rotations, velocities, rates = buf[:a], buf[a:b].reshape(shape_r), buf[b:c].reshape(shape_v), buf[c:d]
    kin = Kinematics(rotations[0], positions[0], velocities[0, :3], rates[0], positions[1:], rotations[1:],
                     velocities[1:, :3], rates[1:], buf[d:e], buf[h:], buf[f:g], positions, velocities)
    kin.cw = buf[g:h]
    return kin


def _skew(w: np.ndarray) -> np.ndarray:
    """control.skew(w) from floats: its matrix product with the 0/+-1 map picks one entry each
    (exact), so the values are the same."""
    x, y, z = w.tolist()
    return np.fromiter((0.0, -z, y, z, 0.0, -x, -y, x, 0.0), float, 9).reshape(3, 3)


def cw_coefficients(position_map: np.ndarray, velocity_map: np.ndarray) -> tuple[float, float, float, float]:
    """(a, c, d, e) of the CW maps, position [[a, 0, 0], [0, 0, 0], [0, 0, c]] and velocity
    [[0, d, 0], [e, 0, 0], [0, 0, 0]] (:func:`cw_rows`; ValueError for maps without this sparsity)."""
    P, V = np.asarray(position_map, float), np.asarray(velocity_map, float)
    mask_p = np.array([[1, 0, 0], [0, 0, 0], [0, 0, 1]], bool)
    mask_v = np.array([[0, 1, 0], [1, 0, 0], [0, 0, 0]], bool)
    if np.any(P[~mask_p] != 0.0) or np.any(V[~mask_v] != 0.0):
        raise ValueError("CW maps without the Clohessy-Wiltshire sparsity")
    return float(P[0, 0]), float(P[2, 2]), float(V[0, 1]), float(V[1, 0])


def cw_rows(position_rows, velocity_rows, coefficients: tuple[float, float, float, float]) -> list:
    """CW pseudo-accelerations, flat x, y, z of each body in turn, of bodies given as rows of
    floats (positions (3,), velocities (>= 3,)): ``positions @ position_map + velocities[:, :3] @
    velocity_map``, the maps given by their :func:`cw_coefficients`. Bit for bit the matrix
    products': each of their entries has one non-zero product (the others add exact zeros), so
    any summation order rounds it once. (x, y, z), (u, v, w) -> (a x + e v, 0 + d u, c z + 0)."""
    a, c, d, e = coefficients
    out = []
    for (x, _, z), vel in zip(position_rows, velocity_rows):
        out += (a * x + e * vel[1], 0.0 + d * vel[0], c * z + 0.0)
    return out
