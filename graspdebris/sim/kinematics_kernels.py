"""Compiled float passes of the truth read and the stepper's tick (graspdebris/jit.py's kernels).

Each kernel is the Python path's per-float loop of :mod:`graspdebris.sim.kinematics` or
:mod:`graspdebris.sim.stepping` written over the arrays themselves (no ``tolist``, no lists,
no ``fromiter``): the same operations in the same order, so the same bits
(tests/unit/test_kinematics_kernels.py). truth_block leaves the matrix products (the world rates,
``rel @ skew.T``, ``rel @ R_d``) to numpy; :func:`truth_read`, the whole read, makes them inside on
contiguous operands (numba calls the BLAS routines numpy does: graspdebris/jit.py), or where
:func:`truth_fused_matches` finds it gives their bits on the machine as OpenBLAS's own arithmetic
(fused multiply-adds; :func:`fused_truth_read` gives the kernel).
"""

from __future__ import annotations

import functools

import numpy as np

from ..jit import awkward_floats, kernel, same_bits, with_fma


@kernel
def truth_block(positions, rotations, velocities, rates, params, block, skew):
    """kinematics.read_kinematics' float loop: fills ``block`` (3 n rows, or 4 n + 1 with the CW
    rows) with the pads' world centres, their offsets from the debris' centre and their
    velocities relative to the debris' centre's (before the debris' rotation's part is taken
    off), then the CW pseudo-accelerations of [debris, agents...] (kinematics.cw_rows), and
    ``skew`` (3, 3) with kinematics._skew of the debris' world rate ``rates[0]``. ``params``:
    (pad_offset, a, c, d, e), the CW maps' kinematics.cw_coefficients."""
    n = positions.shape[0] - 1
    po = params[0]
    px, py, pz = positions[0, 0], positions[0, 1], positions[0, 2]
    vx, vy, vz = velocities[0, 0], velocities[0, 1], velocities[0, 2]
    for i in range(n):
        j = i + 1
        cx = positions[j, 0] + rotations[j, 0, 2] * po
        cy = positions[j, 1] + rotations[j, 1, 2] * po
        cz = positions[j, 2] + rotations[j, 2, 2] * po
        block[i, 0], block[i, 1], block[i, 2] = cx, cy, cz
        block[n + i, 0], block[n + i, 1], block[n + i, 2] = cx - px, cy - py, cz - pz
        wbx, wby = velocities[j, 3], velocities[j, 4]
        k = 2 * n + i
        block[k, 0] = velocities[j, 0] + (rotations[j, 0, 0] * wby - rotations[j, 0, 1] * wbx) * po - vx
        block[k, 1] = velocities[j, 1] + (rotations[j, 1, 0] * wby - rotations[j, 1, 1] * wbx) * po - vy
        block[k, 2] = velocities[j, 2] + (rotations[j, 2, 0] * wby - rotations[j, 2, 1] * wbx) * po - vz
    if block.shape[0] > 3 * n:
        a, c, d, e = params[1], params[2], params[3], params[4]
        for j in range(n + 1):
            k = 3 * n + j
            block[k, 0] = a * positions[j, 0] + e * velocities[j, 1]
            block[k, 1] = 0.0 + d * velocities[j, 0]
            block[k, 2] = c * positions[j, 2] + 0.0
    x, y, z = rates[0, 0], rates[0, 1], rates[0, 2]
    skew[0, 0], skew[0, 1], skew[0, 2] = 0.0, -z, y
    skew[1, 0], skew[1, 1], skew[1, 2] = z, 0.0, -x
    skew[2, 0], skew[2, 1], skew[2, 2] = -y, x, 0.0


@kernel
def cw_one(position, velocity, params, out):
    """kinematics.cw_rows of one body: ``out`` (3,) from its position (3,) and velocity (>= 3,);
    ``params`` as truth_block's."""
    a, c, d, e = params[1], params[2], params[3], params[4]
    out[0] = a * position[0] + e * velocity[1]
    out[1] = 0.0 + d * velocity[0]
    out[2] = c * position[2] + 0.0


@kernel
def step_save(debris_v, v0, agent_v, va0, pads):
    """Before the steps: the debris' linear velocity (3,) into ``v0`` and, with ``pads``, the
    agents' (n, 3) into ``va0`` (Stepper.advance's ``v0`` and ``_agent_velocities()``)."""
    for k in range(3):
        v0[k] = debris_v[k]
    if pads:
        for i in range(agent_v.shape[0]):
            for k in range(3):
                va0[i, k] = agent_v[i, k]


@kernel
def step_settle(impulse, debris_v, debris_f, v0, m, K, pads, pad_force, agent_f, agent_v, va0, mass, dt):
    """After the steps: Stepper._add_impulse (impulse += m (v - v0) - K f, per component) and,
    with ``pads``, Stepper._measure_pad_force (pad_force = f - mass (v - v0) / dt per agent;
    ``agent_f`` the agents' rows of xfrc_applied (n, 6))."""
    for k in range(3):
        impulse[k] = impulse[k] + (m * (debris_v[k] - v0[k]) - K * debris_f[k])
    if pads:
        for i in range(agent_v.shape[0]):
            mi = mass[i]
            for k in range(3):
                pad_force[i, k] = agent_f[i, k] - mi * (agent_v[i, k] - va0[i, k]) / dt


@kernel
def state_bounded(qpos, qvel, warnings, index):
    """True where every qpos and qvel entry is below 1e300 in magnitude (so any order of their
    sum is finite: fewer than 1e8 of them) and ``warnings[index]`` is 0: Stepper.instability's
    usual case (False: its Python test decides)."""
    if qpos.size + qvel.size >= 100_000_000 or warnings[index] != 0:
        return False
    for x in qpos:
        if not abs(x) < 1e300:  # NaN too
            return False
    for x in qvel:
        if not abs(x) < 1e300:
            return False
    return True


@kernel
def forces_write(cw, mass, buf, disturbance, disturbed, thrust, torques, rows):
    """Stepper.apply's writes: ``buf`` (n + 1, 6) = [CW acceleration * mass (n + 1, 1) (+ the
    disturbance force on the debris), its torque; the agents' += thrust (n, 3), their torques
    (n, 3)], then ``buf`` into ``rows`` (the bodies' rows of xfrc_applied); the disturbance (6,)
    only where ``disturbed``."""
    nb = buf.shape[0]
    for i in range(nb):
        m = mass[i, 0]
        for k in range(3):
            buf[i, k] = cw[i, k] * m
    if disturbed:
        for k in range(3):
            buf[0, k] = buf[0, k] + disturbance[k]
        for k in range(3):
            buf[0, 3 + k] = disturbance[3 + k]
    for i in range(nb - 1):
        for k in range(3):
            buf[i + 1, k] = buf[i + 1, k] + thrust[i, k]
        for k in range(3):
            buf[i + 1, 3 + k] = torques[i, k]
    for i in range(nb):
        for k in range(6):
            rows[i, k] = buf[i, k]


def _fma(a, b, c):  # pragma: no cover (replaced by numba's fused multiply-add: fused_truth_read)
    raise RuntimeError("a compiled kernel's fused multiply-add")


def fused_truth_read():
    """The compiled :func:`truth_read` with this module's ``_fma`` numba's fused multiply-add
    (llvm.fma: a * b + c rounded once), or None (no numba, GRASPDEBRIS_NO_JIT); as
    agent/actuator_kernels.py's ``fused_tick``."""
    return with_fma(globals(), truth_read)


@kernel(error_model="numpy")
def truth_read(xpos, xmat, qvel, params, buf, fused=False):
    """Stepper.kinematics' whole truth read in one pass (kinematics.read_kinematics_compiled bit
    for bit): from MuJoCo's rows of [debris, agents...], xpos (N, 3), xmat (N, 9), qvel (N, 6)
    (N = n + 1, contiguous views), fills ``buf`` (8 N + 4 n rows, :func:`truth_rows`; 3 columns)
    with the copies positions (N rows), rotations (3 N), velocities (2 N), the world
    rates (N), then truth_block's block (pad, rel, vrel: n each; the CW rows: N) and pad_body
    (n). The products as numpy makes them, on contiguous operands (the same BLAS calls): each
    rate R_j w_j (gemv), ``rel @ skew.T`` (gemm, the transposed operand) and ``rel @ R_d``; or
    (``fused``) OpenBLAS's small-matrix arithmetic itself: the gemv's row r
    0 + fma(R[r, 2], w[2], fma(R[r, 0], w[0], R[r, 1] w[1])), each gemm entry fused multiply-adds
    over k from 0.0 (:func:`truth_fused_matches` checks that it gives the BLAS calls' bits here)."""
    N = xpos.shape[0]
    n = N - 1
    r_rot, r_vel, r_rate, r_pad = N, 4 * N, 6 * N, 7 * N
    r_rel, r_vrel, r_cw, r_pb = r_pad + n, r_pad + 2 * n, r_pad + 3 * n, r_pad + 3 * n + N
    R = np.empty((3, 3))
    w = np.empty(3)
    for j in range(N):
        for k in range(3):
            buf[j, k] = xpos[j, k]
        for r in range(3):
            for k in range(3):
                x = xmat[j, 3 * r + k]
                buf[r_rot + 3 * j + r, k] = x
                R[r, k] = x
        for k in range(6):
            buf[r_vel + 2 * j + k // 3, k % 3] = qvel[j, k]
        for k in range(3):
            w[k] = qvel[j, 3 + k]
        if fused:
            for k in range(3):
                buf[r_rate + j, k] = 0.0 + _fma(R[k, 2], w[2], _fma(R[k, 0], w[0], R[k, 1] * w[1]))
        else:
            rate = np.dot(R, w)
            for k in range(3):
                buf[r_rate + j, k] = rate[k]
    po = params[0]
    px, py, pz = xpos[0, 0], xpos[0, 1], xpos[0, 2]
    vx, vy, vz = qvel[0, 0], qvel[0, 1], qvel[0, 2]
    rel = np.empty((n, 3))
    for i in range(n):
        j = i + 1
        cx = xpos[j, 0] + xmat[j, 2] * po
        cy = xpos[j, 1] + xmat[j, 5] * po
        cz = xpos[j, 2] + xmat[j, 8] * po
        buf[r_pad + i, 0], buf[r_pad + i, 1], buf[r_pad + i, 2] = cx, cy, cz
        rel[i, 0], rel[i, 1], rel[i, 2] = cx - px, cy - py, cz - pz
        buf[r_rel + i, 0], buf[r_rel + i, 1], buf[r_rel + i, 2] = rel[i, 0], rel[i, 1], rel[i, 2]
        wbx, wby = qvel[j, 3], qvel[j, 4]
        k = r_vrel + i
        buf[k, 0] = qvel[j, 0] + (xmat[j, 0] * wby - xmat[j, 1] * wbx) * po - vx
        buf[k, 1] = qvel[j, 1] + (xmat[j, 3] * wby - xmat[j, 4] * wbx) * po - vy
        buf[k, 2] = qvel[j, 2] + (xmat[j, 6] * wby - xmat[j, 7] * wbx) * po - vz
    a, c, d, e = params[1], params[2], params[3], params[4]
    for j in range(N):
        k = r_cw + j
        buf[k, 0] = a * xpos[j, 0] + e * qvel[j, 1]
        buf[k, 1] = 0.0 + d * qvel[j, 0]
        buf[k, 2] = c * xpos[j, 2] + 0.0
    x, y, z = buf[r_rate, 0], buf[r_rate, 1], buf[r_rate, 2]
    skew = np.empty((3, 3))
    skew[0, 0], skew[0, 1], skew[0, 2] = 0.0, -z, y
    skew[1, 0], skew[1, 1], skew[1, 2] = z, 0.0, -x
    skew[2, 0], skew[2, 1], skew[2, 2] = -y, x, 0.0
    for r in range(3):
        for k in range(3):
            R[r, k] = xmat[0, 3 * r + k]
    if fused:
        for i in range(n):
            for k in range(3):
                t = 0.0
                b = 0.0
                for q in range(3):
                    t = _fma(rel[i, q], skew[k, q], t)
                    b = _fma(rel[i, q], R[q, k], b)
                buf[r_vrel + i, k] = buf[r_vrel + i, k] - t
                buf[r_pb + i, k] = b
        return
    turn = np.dot(rel, skew.T)
    body = np.dot(rel, R)
    for i in range(n):
        for k in range(3):
            buf[r_vrel + i, k] = buf[r_vrel + i, k] - turn[i, k]
            buf[r_pb + i, k] = body[i, k]


@functools.cache
def truth_fused_matches(N: int, draws: int = 400) -> bool:
    """:func:`truth_read` with ``fused`` gives the BLAS calls' bits for N bodies on this machine:
    the whole buffer on random rows (many magnitudes, signed zeros, inf and NaN); False without
    numba."""
    k = fused_truth_read()
    if k is None:
        return False
    rng = np.random.default_rng(20261227 + N)
    for d in range(draws):
        def rows(*shape):
            return awkward_floats(rng, shape, d % 4 == 0)

        args = (rows(N, 3), rows(N, 9), rows(N, 6), rows(5))
        a, b = np.empty((truth_rows(N), 3)), np.empty((truth_rows(N), 3))
        k(*args, a, True)
        k(*args, b, False)
        if not same_bits(a, b):
            return False
    return True


def truth_rows(N: int) -> int:
    """Rows of :func:`truth_read`'s buffer for N bodies (n = N - 1 agents)."""
    return 7 * N + 3 * (N - 1) + N + (N - 1)


@kernel
def tick_save(qvel_rows, scratch, pads):
    """:func:`step_save` on the rows: qvel_rows (N, 6) [debris, agents...]; scratch (3 N,) takes
    the debris' linear velocity then, with ``pads``, the agents' in turn."""
    for k in range(3):
        scratch[k] = qvel_rows[0, k]
    if pads:
        for i in range(1, qvel_rows.shape[0]):
            for k in range(3):
                scratch[3 * i + k] = qvel_rows[i, k]


@kernel
def tick_settle(impulse, qvel_rows, xfrc_rows, scratch, consts, pads, pad_force):
    """:func:`step_settle` on the rows (qvel_rows (N, 6), xfrc_rows (N, 6) [debris, agents...],
    scratch :func:`tick_save`'s), consts (m / dt, K, tick_dt, the agents' masses (n))."""
    m, K, dt = consts[0], consts[1], consts[2]
    for k in range(3):
        impulse[k] = impulse[k] + (m * (qvel_rows[0, k] - scratch[k]) - K * xfrc_rows[0, k])
    if pads:
        for i in range(qvel_rows.shape[0] - 1):
            mi = consts[3 + i]
            for k in range(3):
                pad_force[i, k] = xfrc_rows[i + 1, k] - mi * (qvel_rows[i + 1, k] - scratch[3 * i + 3 + k]) / dt
