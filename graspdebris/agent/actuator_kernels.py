"""Compiled float passes of the actuators' usual tick (graspdebris/jit.py): the wheels' split and
the thruster pair solve's flow and peaks, bit for bit :class:`~graspdebris.agent.actuators.Actuators`'
``_wheels`` and ``_pairs`` (the same operations in the same order; the pair solve's matrix
product stays in numpy between the two kernels); and ``servicer_tick``, the servicer's whole usual
tick in one call (sim/servicer.py ``Thrusters``: the actuators with their matrix products, on
contiguous operands numpy's BLAS calls, and the attitude and reserve books, the attitude traces
added in ``np.einsum``'s order, which ``trace_order_matches`` checks on the machine)."""

from __future__ import annotations

import functools

import numpy as np

from ..jit import awkward_floats, kernel, same_bits, with_fma


@kernel
def wheels_pass(body, state, k, unload, tmax, hmax, mx, dt, rem, main, applied):  # pragma: no cover (compiled)
    """``Actuators._wheels`` on body (n, 2, 3) (force, torque rows, body frame) and the wheels'
    state (n, 7) (slow, h, peak; updated in place): fills rem (n, 6), main (n,), applied (n, 3)."""
    ntmax = -tmax
    for i in range(body.shape[0]):
        fz = body[i, 0, 2]
        mn = 0.0 if 0.0 > fz else fz  # min(max(fz, 0), max_thrust)
        mn = mx if mx < mn else mn
        for j in range(3):  # one body axis (Actuators._wheels' axis())
            tb, sj, hj = body[i, 1, j], state[i, j], state[i, 3 + j]
            sj = sj + k * (tb - sj)
            tw = tb - sj + hj / unload
            tw = ntmax if ntmax > tw else tw
            tw = tmax if tmax < tw else tw
            lo = (hj - hmax) / dt
            tw = lo if lo > tw else tw
            hi = (hj + hmax) / dt  # |h - tw dt| <= hmax
            tw = hi if hi < tw else tw
            tt = tb - tw
            state[i, j] = sj
            state[i, 3 + j] = hj - tw * dt
            rem[i, 3 + j] = tt
            applied[i, j] = tt + (tb - tt)
        # peak: max(|h0|, |h1|, |h2|) as Python's max (the first of equals, NaN kept only first)
        pk = abs(state[i, 3])
        a = abs(state[i, 4])
        if a > pk:
            pk = a
        a = abs(state[i, 5])
        if a > pk:
            pk = a
        p = state[i, 6]
        state[i, 6] = pk if pk > p else p
        rem[i, 0] = body[i, 0, 0]
        rem[i, 1] = body[i, 0, 1]
        rem[i, 2] = fz - mn
        main[i] = mn


@kernel
def pairs_pass(a, main, lim, k_main, k_rcs, rcs, mx, peak, flow):  # pragma: no cover (compiled)
    """``Actuators._pairs`` on the signed pair forces a (n, 6) and the main engines' forces (n,):
    fills flow (n,) kg/s and raises peak (n,) in place -> True; False when a thruster would pass
    its limit (or NaN): nothing written."""
    n = a.shape[0]
    for i in range(n):
        pk = abs(a[i, 0])
        for j in range(1, 6):
            v = abs(a[i, j])
            if v > pk:
                pk = v
        if not pk <= lim:
            return False
    for i in range(n):
        a0, a1, a2, a3, a4, a5 = abs(a[i, 0]), abs(a[i, 1]), abs(a[i, 2]), abs(a[i, 3]), abs(a[i, 4]), abs(a[i, 5])
        pk = a0
        for v in (a1, a2, a3, a4, a5):
            if v > pk:
                pk = v
        mn = main[i]
        flow[i] = mn * k_main + (a0 + a1 + a2 + a3 + a4 + a5) * k_rcs
        pk, pm = pk / rcs, mn / mx
        pk = pk if pk >= pm else pm
        if pk > peak[i]:  # np.maximum(thruster_peak, peak) on finite values
            peak[i] = pk
    return True


@functools.cache
def trace_order_matches(rng_seed: int = 20261225) -> bool:
    """numpy's ``einsum("nij,nij->n", A, B)`` on contiguous (n, 3, 3) operands adds the nine
    products as :func:`servicer_tick` does (two lanes, (((0 + p6) + p4) + p2) + p0 + p8 and
    (((0 + p7) + p5) + p3) + p1 + 0, then their sum added to 0: its SIMD inner loop without
    fused multiply-adds) on 3,000 random draws here: else the kernel is not used (the Python
    path's einsum stays)."""
    rng = np.random.default_rng(rng_seed)
    for n in (1, 2, 3, 4, 6):
        a = rng.normal(size=(600, n, 3, 3)) * np.exp(rng.normal(size=(600, n, 3, 3)) * 2.0)
        b = rng.normal(size=(600, n, 3, 3))
        for k in range(600):
            ref = np.einsum("nij,nij->n", a[k], b[k])
            p = (a[k] * b[k]).reshape(n, 9)
            lane0 = ((((0.0 + p[:, 6]) + p[:, 4]) + p[:, 2]) + p[:, 0]) + p[:, 8]
            lane1 = ((((0.0 + p[:, 7]) + p[:, 5]) + p[:, 3]) + p[:, 1]) + 0.0
            if not np.array_equal((0.0 + (lane0 + lane1)).view(np.int64), ref.view(np.int64)):
                return False
    return True


def _fma(a, b, c):  # pragma: no cover (replaced by numba's fused multiply-add: fused_tick)
    raise RuntimeError("a compiled kernel's fused multiply-add")


def fused_tick():
    """The compiled ``servicer_tick`` with this module's ``_fma`` numba's fused multiply-add
    (llvm.fma: a * b + c rounded once), or None (no numba, GRASPDEBRIS_NO_JIT)."""
    return with_fma(globals(), servicer_tick)


@kernel  # (error_model "python", as wheels_pass and pairs_pass: a division by zero raises)
def servicer_tick(force_w, torque_w, R_a, R_d, state, acts, pack, time_s, fused):  # pragma: no cover (compiled)
    """One usual tick of the servicer's actuators and their books in one call: ``Actuators.__call__``
    (the body wrenches, ``wheels_pass``, the pair solve's product, ``pairs_pass``, the propellant,
    the world wrenches) and ``Thrusters.__call__``'s attitude traces and ``thruster_books``, the
    same operations in the same order. The matrix products (contiguous operands, as numpy gets
    them): numpy's BLAS calls, or (``fused``) OpenBLAS's small-matrix arithmetic itself, each entry
    a sequence of fused multiply-adds over k from 0.0 (sim/servicer.py checks it gives the BLAS
    calls' bits on the machine before using it).

    force_w, torque_w (n, 3) world; R_a (n, 3, 3), R_d (3, 3) contiguous; state (n, 7) the wheels';
    acts (2, n): thruster peak, propellant used; pack: par (13: the wheel low-pass k, unload time,
    wheel torque and momentum limits, max thrust, dt, the pairs' limit, flow per newton main and
    rcs, rcs thrust, the attitude cosine limit, the propellant at the reserve, flow to thrust),
    Q (n, 3, 3) the attitudes, the pair solve's inverse (6, 6; its transpose the product's
    operand), att (2, n): the attitude cosines' minimum, when the limit was first passed, buf
    (2, n, 2, 3): the body wrenches, the world wrenches applied (out); all written in place.
    -> (code, out (2, n): the flow kg/s, the equivalent thrust N): code 1 done, 2 done and a tank
    at its reserve, 0 a thruster past its limit (or NaN): only the wheels' state, the body wrenches
    and the thrusters' torques (in buf[1][:, 1]) written, the general path takes it on."""
    n = R_a.shape[0]
    par = pack[:13]
    Q = pack[13 : 13 + 9 * n].reshape(n, 3, 3)
    pinv_T = pack[13 + 9 * n : 49 + 9 * n].reshape(6, 6).T
    att = pack[49 + 9 * n : 49 + 11 * n].reshape(2, n)
    buf = pack[49 + 11 * n : 49 + 23 * n].reshape(2, n, 2, 3)
    k, unload, tmax, hmax, mx, dt = par[0], par[1], par[2], par[3], par[4], par[5]
    lim, k_main, k_rcs, rcs = par[6], par[7], par[8], par[9]
    body, world = buf[0], buf[1]
    inp = np.empty((2, 3))
    for i in range(n):  # inp @ R_a: the body frame
        for j in range(3):
            inp[0, j] = force_w[i, j]
            inp[1, j] = torque_w[i, j]
        if fused:
            for r in range(2):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(inp[r, q], R_a[i, q, c], acc)
                    body[i, r, c] = acc
        else:
            np.dot(inp, R_a[i], body[i])
    rem, main, applied = np.empty((n, 6)), np.empty(n), np.empty((n, 3))
    ntmax = -tmax
    for i in range(n):  # wheels_pass
        fz = body[i, 0, 2]
        mn = 0.0 if 0.0 > fz else fz
        mn = mx if mx < mn else mn
        for j in range(3):
            tb, sj, hj = body[i, 1, j], state[i, j], state[i, 3 + j]
            sj = sj + k * (tb - sj)
            tw = tb - sj + hj / unload
            tw = ntmax if ntmax > tw else tw
            tw = tmax if tmax < tw else tw
            lo = (hj - hmax) / dt
            tw = lo if lo > tw else tw
            hi = (hj + hmax) / dt
            tw = hi if hi < tw else tw
            tt = tb - tw
            state[i, j] = sj
            state[i, 3 + j] = hj - tw * dt
            rem[i, 3 + j] = tt
            applied[i, j] = tt + (tb - tt)
        pk = abs(state[i, 3])
        a = abs(state[i, 4])
        if a > pk:
            pk = a
        a = abs(state[i, 5])
        if a > pk:
            pk = a
        p = state[i, 6]
        state[i, 6] = pk if pk > p else p
        rem[i, 0] = body[i, 0, 0]
        rem[i, 1] = body[i, 0, 1]
        rem[i, 2] = fz - mn
        main[i] = mn
    out = np.empty((2, n))
    if fused:  # (n, 6) signed pair forces, rem @ pinv^T
        pf = np.empty((n, 6))
        for i in range(n):
            for c in range(6):
                acc = 0.0
                for q in range(6):
                    acc = _fma(rem[i, q], pinv_T[q, c], acc)
                pf[i, c] = acc
    else:
        pf = np.dot(rem, pinv_T)
    for i in range(n):  # pairs_pass' test: nothing written past a limit
        pk = abs(pf[i, 0])
        for j in range(1, 6):
            v = abs(pf[i, j])
            if v > pk:
                pk = v
        if not pk <= lim:
            for i2 in range(n):
                for j in range(3):
                    world[i2, 1, j] = rem[i2, 3 + j]
            return 0, out
    peak, used = acts[0], acts[1]
    for i in range(n):
        a0, a1, a2 = abs(pf[i, 0]), abs(pf[i, 1]), abs(pf[i, 2])
        a3, a4, a5 = abs(pf[i, 3]), abs(pf[i, 4]), abs(pf[i, 5])
        pk = a0
        for v in (a1, a2, a3, a4, a5):
            if v > pk:
                pk = v
        mn = main[i]
        out[0, i] = mn * k_main + (a0 + a1 + a2 + a3 + a4 + a5) * k_rcs
        pk, pm = pk / rcs, mn / mx
        pk = pk if pk >= pm else pm
        if pk > peak[i]:
            peak[i] = pk
    for i in range(n):  # propellant_used += flow * dt; the applied torques; body @ R_a^T: the world
        used[i] = used[i] + out[0, i] * dt
        for j in range(3):
            body[i, 1, j] = applied[i, j]
        if fused:
            for r in range(2):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(body[i, r, q], R_a[i, c, q], acc)
                    world[i, r, c] = acc
        else:
            np.dot(body[i], R_a[i].T, world[i])
    # the books: cos of each agent's attitude error from the trace of (R_d Q_i)^T R_a (einsum's order)
    cos_limit, reserve_used, flow_to_thrust = par[10], par[11], par[12]
    cos_min, over_at = att[0], att[1]
    RQ = np.empty((3, 3))
    for i in range(n):
        if fused:
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(R_d[r, q], Q[i, q, c], acc)
                    RQ[r, c] = acc
        else:
            np.dot(R_d, Q[i], RQ)
        l0 = (((0.0 + RQ[2, 0] * R_a[i, 2, 0]) + RQ[1, 1] * R_a[i, 1, 1]) + RQ[0, 2] * R_a[i, 0, 2]) \
            + RQ[0, 0] * R_a[i, 0, 0]
        l0 = l0 + RQ[2, 2] * R_a[i, 2, 2]
        l1 = (((0.0 + RQ[2, 1] * R_a[i, 2, 1]) + RQ[1, 2] * R_a[i, 1, 2]) + RQ[1, 0] * R_a[i, 1, 0]) \
            + RQ[0, 1] * R_a[i, 0, 1]
        l1 = l1 + 0.0
        trace = 0.0 + (l0 + l1)
        c = (trace - 1.0) * 0.5
        m = cos_min[i]
        if not c >= m and m == m:
            cos_min[i] = c
        if c < cos_limit and np.isnan(over_at[i]):
            over_at[i] = time_s
    top = used[0]
    for i in range(1, n):
        if used[i] > top:
            top = used[i]
    for i in range(n):
        out[1, i] = out[0, i] * flow_to_thrust
    return (2 if top >= reserve_used else 1), out


@functools.cache
def tick_fused_matches(n: int, draws: int = 400) -> bool:
    """``servicer_tick`` with ``fused`` gives the BLAS calls' bits for n agents on this machine:
    every output of both on random ticks (many magnitudes, signed zeros, inf and NaN, thrusters
    past their limits); False without the compiled kernel."""
    k = fused_tick()
    if k is None:
        return False
    rng = np.random.default_rng(20261225 + n)
    for d in range(draws):
        def rows(*shape):
            return awkward_floats(rng, shape, d % 4 == 0)

        par = np.abs(rng.standard_normal(13)) + 0.1
        par[6] = 1e30 if d % 3 else 1.0  # the pairs' limit: most ticks within it
        pack = np.concatenate([par, rows(9 * n), rows(36), np.ones(n), np.full(n, np.nan), rows(12 * n)])
        args = (rows(n, 3), rows(n, 3), rows(n, 3, 3), rows(3, 3))
        state, acts = rows(n, 7), np.abs(rows(2, n))
        outs = []
        for fused in (True, False):
            st, ac, pk = state.copy(), acts.copy(), pack.copy()
            code, out = k(*args, st, ac, pk, 0.5, fused)
            outs.append((np.array([float(code)]), out if code else out[:0], st, ac, pk))
        for a, b in zip(*outs):
            if not same_bits(a, b):
                return False
    return True
