"""Compiled kernels of the controller's per-tick laws outside the allocator (graspdebris/jit.py):
the hold command's float passes (:meth:`FormationController.hold_command`: the pushes the
authority is asked for, the wrench limit with
its push; the residual filter, the force sums and the hold law's tangential error in one call;
the final sums), the attitude
torques' pass over the agents (sim/reaction_torques.py) and the servicer thrusters' attitude
and reserve book-keeping (:class:`graspdebris.sim.servicer.Thrusters`).

Each is the Python path's float operations in its order (the unit test,
tests/unit/test_control_kernels.py, checks them bit for bit on random inputs, NaN and inf
included); matrix products, ``einsum`` and ``linalg`` stay in numpy, their results passed in.
``np.add.reduce`` over a (n, 3) array, either axis, adds its elements in index order to its
identity +0.0 (numpy's pairwise sum is a plain loop under eight elements; the axis-0 reduction
runs row after row; the +0.0 start turns a sum of -0.0 into +0.0): the kernels add them so.
"""

from __future__ import annotations

import numpy as np

from ..jit import compiled, kernel
from . import control


@kernel(error_model="numpy")
def wrench_limited(F_b, Ma_b, a_b, M, tau_b, sides, has_reserve, use, reserve):
    """hold_command's limited correction: WrenchLimit(F_b - Ma_b, tau_b) (sides (4, 6): the full
    authority's + and - sides, the reserve's (used where has_reserve)), then the push:
    -> (push M a_b + dF (3,), torque (3,)). use, reserve: limited.py's AUTHORITY_USE and
    PUSH_RESERVE (arguments: a kernel reads no other module's globals, graspdebris/jit.py)."""
    v = np.empty(6)
    for k in range(3):
        v[k] = F_b[k] - Ma_b[k]
        v[3 + k] = tau_b[k]
    use1 = 0.0
    for k in range(6):
        x = v[k]
        use1 += abs(x) / (sides[0, k] if x >= 0.0 else sides[1, k])
    push, scale = 1.0, 1.0
    if not use1 <= use:
        t = use / use1
        if has_reserve:
            use2 = 0.0
            for k in range(6):
                x = v[k]
                use2 += abs(x) / (sides[2, k] if x >= 0.0 else sides[3, k])
            den = use - use2 * t
            if den > 0.0 and use2 * (1.0 - t) <= den:
                beta = use2 * (1.0 - t) / den
                push = 1.0 - beta * (1.0 - reserve)
            else:
                scale = use / use2 if use2 > use else 1.0
                push = reserve
                for k in range(6):
                    v[k] = v[k] * scale
        else:
            for k in range(6):
                v[k] = v[k] * t
    F = np.empty(3)
    tq = np.empty(3)
    pM = push * M
    for k in range(3):
        F[k] = pM * a_b[k] + v[k]
        tq[k] = v[3 + k]
    return F, tq



@kernel(error_model="numpy")
def hold_pushes(a_b, M, m_a, reserve):
    """hold_command's pushes before the authority: -> (M a_b, m_a a_b, (reserve M) a_b, any a_b
    nonzero (NaN counts, as np.logical_or.reduce))."""
    Ma = np.empty(3)
    ma = np.empty(3)
    rs = np.empty(3)
    rM = reserve * M
    some = False
    for k in range(3):
        Ma[k] = M * a_b[k]
        ma[k] = m_a * a_b[k]
        rs[k] = rM * a_b[k]
        some = some or a_b[k] != 0.0
    return Ma, ma, rs, some


@kernel(error_model="numpy")
def hold_after(r, accel_world, cw_debris, force_accel, alpha, f_w, M, external_force, observer, pad_b, hold_b, nrm_b):
    """hold_command's float passes around the allocation, in one call (none reads what another
    writes before it): the residual filter, in place, r (3,) += alpha (accel_world - cw_debris -
    force_accel - r) (force_accel: the tick before's); fsum = f_w (n, 3) summed over its rows,
    force_accel = fsum / M and a_stack = (fsum + external_force) / M (observer) or force_accel + r;
    hold_force's tangential error e_b - (e_b . nrm_b) nrm_b, e_b = hold_b - pad_b (body frame, its
    product with R_d.T in numpy) -> (force_accel (3,), a_stack (3,), tangential error (n, 3))."""
    r0, r1, r2 = r[0], r[1], r[2]
    r[0] = r0 + alpha * (accel_world[0] - cw_debris[0] - force_accel[0] - r0)
    r[1] = r1 + alpha * (accel_world[1] - cw_debris[1] - force_accel[1] - r1)
    r[2] = r2 + alpha * (accel_world[2] - cw_debris[2] - force_accel[2] - r2)
    n = f_w.shape[0]
    fa = np.empty(3)
    st = np.empty(3)
    for k in range(3):
        s = 0.0  # (np.add.reduce: from its identity +0.0, row after row)
        for i in range(n):
            s = s + f_w[i, k]
        fa[k] = s / M
        st[k] = (s + external_force[k]) / M if observer else fa[k] + r[k]
    m = pad_b.shape[0]
    tan = np.empty((m, 3))
    for i in range(m):
        e0, e1, e2 = hold_b[i, 0] - pad_b[i, 0], hold_b[i, 1] - pad_b[i, 1], hold_b[i, 2] - pad_b[i, 2]
        m0, m1, m2 = nrm_b[i, 0], nrm_b[i, 1], nrm_b[i, 2]
        d = ((0.0 + e0 * m0) + e1 * m1) + e2 * m2  # (np.add.reduce: from its identity, in order)
        tan[i, 0] = e0 - d * m0
        tan[i, 1] = e1 - d * m1
        tan[i, 2] = e2 - d * m2
    return fa, st, tan


@kernel(error_model="numpy")
def hold_sum(f_cmd, m_a, a_stack, rider, has_rider, e_t, vrel_w, kp, kd):
    """(n, 3): f_cmd + m_a a_stack + Fh, or with riders f_cmd + m_a (a_stack + rider) + Fh, Fh the
    hold force kp e_t - kd vrel_w (kp = m_a kp_hold, kd = m_a kd_hold)."""
    n = f_cmd.shape[0]
    out = np.empty((n, 3))
    for i in range(n):
        for k in range(3):
            fh = kp * e_t[i, k] - kd * vrel_w[i, k]
            if has_rider:
                out[i, k] = (f_cmd[i, k] + m_a * (a_stack[k] + rider[i, k])) + fh
            else:
                out[i, k] = (f_cmd[i, k] + m_a * a_stack[k]) + fh
    return out


@kernel(error_model="numpy")
def torques_with_reaction(e, w_a, w_d, R_a, thrust, less, kp, kd, lever, touched, all_on):
    """The float pass of sim/reaction_torques.py: e (n, 3) vee errors, less (1, 3)
    or (n, 3) (a row each, or one for all), touched (n,) bool (every row where all_on)."""
    n = e.shape[0]
    out = np.empty((n, 3))
    wdx, wdy, wdz = w_d[0], w_d[1], w_d[2]
    one = less.shape[0] == 1
    for i in range(n):
        qx = kp * e[i, 0] - kd * (w_a[i, 0] - wdx)
        qy = kp * e[i, 1] - kd * (w_a[i, 1] - wdy)
        qz = kp * e[i, 2] - kd * (w_a[i, 2] - wdz)
        if all_on or touched[i]:
            j = 0 if one else i
            ax, ay, az = R_a[i, 0, 2] * lever, R_a[i, 1, 2] * lever, R_a[i, 2, 2] * lever
            bx, by, bz = thrust[i, 0] - less[j, 0], thrust[i, 1] - less[j, 1], thrust[i, 2] - less[j, 2]
            out[i, 0] = qx + (ay * bz - az * by)
            out[i, 1] = qy + (az * bx - ax * bz)
            out[i, 2] = qz + (ax * by - ay * bx)
        else:
            out[i, 0] = qx + 0.0
            out[i, 1] = qy + 0.0
            out[i, 2] = qz + 0.0
    return out


@kernel(error_model="numpy")
def thruster_books(traces, cos_min, cos_limit, over_at, time_s, propellant_used, reserve_used, flow, flow_to_thrust):
    """Thrusters.__call__'s book-keeping from the attitude traces (n,): cosines (t - 1) / 2, each
    agent's smallest (np.minimum's choice, a NaN kept) in cos_min, over_at[i] = time_s where a
    cosine is under cos_limit and over_at[i] is NaN (in place); -> whether Python's max of
    propellant_used (n,) (its first NaN wins) is at least reserve_used, and the equivalent thrust
    flow (n,) x flow_to_thrust."""
    n = traces.shape[0]
    for i in range(n):
        c = (traces[i] - 1.0) * 0.5
        m = cos_min[i]
        if not c >= m and m == m:
            cos_min[i] = c
        if c < cos_limit and np.isnan(over_at[i]):
            over_at[i] = time_s
    top = propellant_used[0]
    for i in range(1, n):
        if propellant_used[i] > top:
            top = propellant_used[i]
    eq = np.empty(flow.shape[0])
    for i in range(flow.shape[0]):
        eq[i] = flow[i] * flow_to_thrust
    return top >= reserve_used, eq


@kernel(error_model="numpy")
def thrust_norms(T, lim):
    """control.saturate_norm's test: -> (|T_i| (n,), |T_i| > lim (n,), any): the norm as
    np.sqrt(np.add.reduce(T * T, axis=1)) computes it."""
    n = T.shape[0]
    norm = np.empty(n)
    clipped = np.empty(n, np.bool_)
    some = False
    for i in range(n):
        a, b, c = T[i, 0], T[i, 1], T[i, 2]
        v = np.sqrt(((0.0 + a * a) + b * b) + c * c)
        norm[i] = v
        clipped[i] = v > lim
        some = some or v > lim
    return norm, clipped, some


_norms: list = []  # [thrust_norms compiled, or None], once asked
# [(T, tmax, norm, clipped)] or [None]: a thrust whose test a compiled caller made as thrust_norms does
# and found nothing past tmax x (1 + 1e-9) (sim/hold_kernels.py's tick); taken once, by that T itself
given_norms: list = [None]


def compiled_saturate_norm(T: np.ndarray, tmax: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`graspdebris.sim.control.saturate_norm` (its Python path where a thrust is clipped,
    or without the kernel), the usual case's norms and test compiled: T itself, nothing clipped
    (the norms ``given_norms`` holds for this very T and limit, else the kernel's)."""
    g = given_norms[0]
    if g is not None:
        given_norms[0] = None
        if g[0] is T and g[1] == tmax:
            return T, g[3], g[2]
    if not _norms:
        _norms.append(compiled(thrust_norms))
    k = _norms[0]
    if k is not None:
        norm, clipped, some = k(T, tmax * (1 + 1e-9))
        if not some:
            return T, clipped, norm
    return control.saturate_norm(T, tmax)


_NAMES = ("hold_pushes", "hold_after", "wrench_limited", "hold_sum", "torques_with_reaction", "thruster_books", "thrust_norms")


class ControlKernels:
    """The compiled kernels of this module, as attributes of the same names."""

    def __init__(self, fns: dict):
        self.__dict__.update(fns)


def control_kernels() -> ControlKernels | None:
    """The compiled kernels, or None (no numba, or GRASPDEBRIS_NO_JIT): the callers' Python paths."""
    fns = {}
    for name in _NAMES:
        f = compiled(globals()[name])
        if f is None:
            return None
        fns[name] = f
    return ControlKernels(fns)
