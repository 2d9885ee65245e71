"""The servicer's hold tick in one compiled call (graspdebris/jit.py): the float passes and matrix
products of :meth:`FormationController.hold_command` (the pushes, the authority's reuse test, the
limited attitude law, the wrench limit, the allocator's fast path: its reuse, basis, cone and
thruster tests, the forces, the residual filter, the force sums, the hold law and the final sums)
where the controller's compiled path would take them, with the usual inputs: no observer, no
riders, no given torque, no peak normal tracking, every pad present.

``hold_tick`` answers 0 (done: the thrust, the forces and the two accelerations written, and the
thrust's norms as control.saturate_norm tests them: none past the limit; 3: the same, some past it), 1 (some
test the compiled kernels' path answers in Python fails: an authority to solve again, a pad off;
nothing written, the caller takes its usual path) or 2 (the allocator's fast path fails: the
wrench, its torque and the body acceleration written for the LP's re-solve; nothing else).
The same operations in the same order as sim/control_kernels.py's and agent/allocation_kernels.py's
kernels and the numpy products between them: each product is numba's ``@`` on the operands numpy
sees (contiguous, or the transpose of a contiguous matrix, as numpy's; the same OpenBLAS routine,
tests/unit/test_hold_kernels.py checks it against the Python path on random draws).
 Where B[2] is 1 (sim/hold_tick.py's check on the machine finds it gives the
BLAS calls' bits) the 3 x 3 products are written out as OpenBLAS's own arithmetic (gemm: fused
multiply-adds over k from 0.0; gemv on a C-contiguous 3 x 3 matrix's columns: plain sums from 0.0),
where B[2] is 2 the matrix-vector products A @ x of C-contiguous A (gemv: four lanes of fused
multiply-adds, (l0 + l2) + (l1 + l3), the rest onto it; three columns: their own order), 3 both;
no BLAS call each.

:class:`~graspdebris.sim.hold_tick.HoldTick` keeps the constants packed in one float array B (:func:`layout`: ``c``, the
controller's gains, the authority's reuse data and sides, the allocator's tests; the vee map, the
debris inertia, the fit maps; K, ``L`` the last LP solution and vz), each segment rewritten when
the controller's authority or the allocator's last solution changes: one argument for what were
sixteen (each argument of a compiled call costs some 0.15 us). Slices of B are C-contiguous views,
numpy's layouts of the operands (vz, F-ordered in numpy, as its transpose's rows); the products'
bits do not depend on where in memory an operand starts (OpenBLAS's gemv, gemm and dot on this
machine: none of 2,000 draws at each of 8 offsets per shape differed; the unit tests check it and the
whole tick).
"""

from __future__ import annotations

import numpy as np

from ..jit import kernel, with_fma

_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0
VEE9_T = np.ascontiguousarray((0.5 * _EPS.transpose(0, 2, 1)).reshape(3, 9).T)  # sim/control.py's, the same floats
C_FIXED = 72  # c's entries before the allocator's contact directions and normal limits


def _fma(a, b, c):  # pragma: no cover (replaced by numba's fused multiply-add: fused_hold_tick)
    raise RuntimeError("a compiled kernel's fused multiply-add")


def fused_hold_tick():
    """The compiled ``hold_tick`` with this module's ``_fma`` numba's fused multiply-add (llvm.fma:
    a * b + c rounded once), or None (no numba, GRASPDEBRIS_NO_JIT)."""
    return with_fma(globals(), hold_tick)


@kernel(error_model="numpy")
def hold_tick(R_d, w_d, p_d, v_d, a_w, R_ref, pos_ref, has_pos, f_min, accel_world, cw_debris, pad_b, vrel_w,
              hold_b, nrm_b, present, r, force_accel, B, X, norm, clipped):
    """One hold tick (module docstring); B the packed constants as :func:`layout` lays them out; X
    (2n + 3, 3) the thrust, the forces (world) and o2; norm (n,), clipped (n,) saturate_norm's test."""
    for i in range(present.shape[0]):
        if not present[i]:
            return 1
    n = pad_b.shape[0]
    thrust, f_w, o2 = X[:n], X[n:2 * n], X[2 * n:2 * n + 3]
    nb = int(B[0])  # basis rows (layout's offsets, each segment from a multiple of 8 entries)
    oc = 8
    ov = oc + (72 + 4 * n + 7) // 8 * 8
    oi = ov + 32
    oZ = oi + 16
    oZa = oZ + (3 * n * n + 7) // 8 * 8
    oSf = oZa + (3 * n + 7) // 8 * 8
    oSa = oSf + (18 * n * n + 7) // 8 * 8
    oK = oSa + (18 * n + 7) // 8 * 8
    oL = oK + (27 * n + 7) // 8 * 8
    ovz = oL + (10 + 3 * n + nb + 7) // 8 * 8
    c, L = B[oc:oc + 72 + 4 * n], B[oL:oL + 10 + 3 * n + nb]
    vee, inertia = B[ov:ov + 27].reshape(9, 3), B[oi:oi + 9].reshape(3, 3)
    Z, Za = B[oZ:oZ + 3 * n * n].reshape(n, 3 * n), B[oZa:oZa + 3 * n].reshape(n, 3)
    Sf, Sa = B[oSf:oSf + 18 * n * n].reshape(6 * n, 3 * n), B[oSa:oSa + 18 * n].reshape(6 * n, 3)
    K = B[oK:oK + 27 * n].reshape(3 * n, 9)
    own, ownv = B[2] == 1.0 or B[2] == 3.0, B[2] >= 2.0  # (bits: 1 the 3 x 3 products, 2 the matrix-vector ones)

    def mv(A, x):  # A @ x, A (p, k) C-contiguous: gemv's 4 lanes of fused multiply-adds here, 3 x 3 its own order
        p, k = A.shape
        y = np.empty(p)
        kk = k - k % 4
        for i in range(p):
            if k == 3:
                y[i] = _fma(A[i, 2], x[2], _fma(A[i, 0], x[0], A[i, 1] * x[1]))
                continue
            l0 = l1 = l2 = l3 = 0.0
            for q in range(0, kk, 4):
                l0, l1 = _fma(A[i, q], x[q], l0), _fma(A[i, q + 1], x[q + 1], l1)
                l2, l3 = _fma(A[i, q + 2], x[q + 2], l2), _fma(A[i, q + 3], x[q + 3], l3)
            s = (l0 + l2) + (l1 + l3)
            for q in range(kk, k):
                s = _fma(A[i, q], x[q], s)
            y[i] = s
        return y

    def vm(x, A):  # x @ A, A (3, 3) C-contiguous (or the transpose's A.T @ x): gemv's sums from 0.0
        y = np.empty(3)
        for j in range(3):
            s = 0.0
            for q in range(3):
                s = s + x[q] * A[q, j]
            y[j] = s
        return y

    def mt(A, R):  # A @ R.T, A (m, 3), R (3, 3) C-contiguous: gemm's fused multiply-adds over q from 0.0
        Y = np.empty((A.shape[0], 3))
        for i in range(A.shape[0]):
            for j in range(3):
                s = 0.0
                for q in range(3):
                    s = _fma(A[i, q], R[j, q], s)
                Y[i, j] = s
        return Y

    a_b = vm(a_w, R_d) if own else a_w @ R_d
    M, m_a, reserve = c[0], c[1], c[2]
    Ma, ma, rs = np.empty(3), np.empty(3), np.empty(3)  # (control_kernels.hold_pushes)
    rM = reserve * M
    some = False
    for k in range(3):
        Ma[k] = M * a_b[k]
        ma[k] = m_a * a_b[k]
        rs[k] = rM * a_b[k]
        some = some or a_b[k] != 0.0
    # the authorities at the full push and at the reserve: reused (FormationAllocator.authority)
    if c[13] == 0.0 or not c[14] == f_min:
        return 1
    d0, d1, d2 = Ma[0] - c[15], Ma[1] - c[16], Ma[2] - c[17]
    d3, d4, d5 = ma[0] - c[18], ma[1] - c[19], ma[2] - c[20]
    if not d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5 <= c[12]:
        return 1
    if some:
        if c[21] == 0.0 or not c[22] == f_min:
            return 1
        d0, d1, d2 = rs[0] - c[23], rs[1] - c[24], rs[2] - c[25]
        d3, d4, d5 = ma[0] - c[26], ma[1] - c[27], ma[2] - c[28]
        if not d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5 <= c[12]:
            return 1
    elif c[29] == 0.0:
        return 1
    if has_pos:  # F_w = M a_w - M (kp_pos (p - pos_ref) + kd_pos v), F_b = F_w @ R_d
        kp, kd = c[6], c[7]
        Fw = np.empty(3)
        for k in range(3):
            Fw[k] = M * a_w[k] - M * (kp * (p_d[k] - pos_ref[k]) + kd * v_d[k])
        F_b = vm(Fw, R_d) if own else Fw @ R_d
    else:
        F_b = Ma
    # limited.limited_debris_torque: inertia @ (R_d.T @ (kp e - kd w_d)), e = (R_ref @ R_d.T).ravel() @ vee
    E = mt(R_ref, R_d) if own else R_ref @ R_d.T
    e = E.ravel() @ vee
    x = np.empty(3)
    for k in range(3):
        x[k] = c[4] * e[k] - c[5] * w_d[k]
    y3 = vm(x, R_d) if own else R_d.T @ x
    tau_b = mv(inertia, y3) if ownv else inertia @ y3
    # control_kernels.wrench_limited (sides at c[48:72], has_reserve c[8], AUTHORITY_USE c[3])
    use = c[3]
    v = np.empty(6)
    for k in range(3):
        v[k] = F_b[k] - Ma[k]
        v[3 + k] = tau_b[k]
    use1 = 0.0
    for k in range(6):
        y = v[k]
        use1 += abs(y) / (c[48 + k] if y >= 0.0 else c[54 + k])
    push = 1.0
    if not use1 <= use:
        t = use / use1
        if c[8] != 0.0:
            use2 = 0.0
            for k in range(6):
                y = v[k]
                use2 += abs(y) / (c[60 + k] if y >= 0.0 else c[66 + k])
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
    pM = push * M
    w = np.empty(6)
    for k in range(3):
        w[k] = pM * a_b[k] + v[k]
        w[3 + k] = v[3 + k]
    # FormationAllocator's fast path (allocation_kernels: fast_z, basis_cones, fits_pairs)
    ma2 = c[35]
    af = np.empty(3)
    for k in range(3):
        af[k] = ma2 * a_b[k]
    ok = L[0] == f_min
    z, dsq, wsq = np.empty(9), np.empty(6), np.empty(6)
    for j in range(6):
        dd = w[j] - L[1 + j]
        z[j] = dd
        dsq[j] = dd * dd
        wsq[j] = c[36 + j]
    for j in range(3):
        z[6 + j] = af[j] - L[7 + j]
    ok = ok and dsq @ wsq <= c[30]
    nv = nb
    if ok and nv > 0:  # z @ vz, vz (9, k) as numpy has it: its transpose's rows stored (B[1]: F order), or its rows
        if B[1] != 0.0:
            V = B[ovz:ovz + 9 * nb].reshape(nb, 9)
            vv = mv(V, z) if ownv else z @ V.T
        else:
            vv = z @ B[ovz:ovz + 9 * nb].reshape(9, nb)
        o = 10 + 3 * n
        tol = c[31]
        for j in range(nv):
            y = vv[j] + L[o + j]
            if not y <= tol:
                ok = False
                break
    f = np.empty((n, 3))
    if ok:
        kz = mv(K, z) if ownv else K @ z
        for i in range(n):
            for j in range(3):
                f[i, j] = L[10 + 3 * i + j] + kz[3 * i + j]
        lo, cone_k = 0.5 * f_min - 1e-9, c[32]
        for i in range(n):
            x0, x1, x2 = f[i, 0], f[i, 1], f[i, 2]
            q = C_FIXED + 3 * i
            fn = x0 * c[q] + x1 * c[q + 1] + x2 * c[q + 2]
            if not (fn >= lo and fn <= c[C_FIXED + 3 * n + i] and x0 * x0 + x1 * x1 + x2 * x2 <= cone_k * (fn * fn) + 1e-12):
                ok = False
                break
    if ok:
        fr = f.reshape(3 * n)
        if ownv:
            zf, za, sf, sa = mv(Z, fr), mv(Za, af), mv(Sf, fr), mv(Sa, af)
        else:
            zf, za, sf, sa = Z @ fr, Za @ af, Sf @ fr, Sa @ af
        main_lim, rcs_lim = c[33], c[34]
        for i in range(n):
            mm = zf[i] + za[i]
            if mm < 0.0:
                mm = 0.0
            if mm > main_lim:
                mm = main_lim
            for j in range(6):
                s = sf[6 * i + j] + sa[6 * i + j]
                s -= mm * c[42 + j]
                if not abs(s) <= rcs_lim:
                    ok = False
    if not ok:  # the LP again: its wrench, torque and acceleration
        for k in range(3):
            o2[0, k] = w[k]
            o2[1, k] = w[3 + k]
            o2[2, k] = a_b[k]
        return 2
    # the forces in the world frame; control_kernels.hold_after (no observer), _hold_sum's products, hold_sum
    fw = mt(f, R_d) if own else f @ R_d.T
    alpha = c[9]
    r0, r1, r2 = r[0], r[1], r[2]
    r[0] = r0 + alpha * (accel_world[0] - cw_debris[0] - force_accel[0] - r0)
    r[1] = r1 + alpha * (accel_world[1] - cw_debris[1] - force_accel[1] - r1)
    r[2] = r2 + alpha * (accel_world[2] - cw_debris[2] - force_accel[2] - r2)
    for k in range(3):
        s = 0.0
        for i in range(n):
            s = s + fw[i, k]
        o2[0, k] = s / M
        o2[1, k] = o2[0, k] + r[k]
    m = pad_b.shape[0]
    tan = np.empty((m, 3))
    for i in range(m):
        e0, e1, e2 = hold_b[i, 0] - pad_b[i, 0], hold_b[i, 1] - pad_b[i, 1], hold_b[i, 2] - pad_b[i, 2]
        m0, m1, m2 = nrm_b[i, 0], nrm_b[i, 1], nrm_b[i, 2]
        dn = ((0.0 + e0 * m0) + e1 * m1) + e2 * m2
        tan[i, 0] = e0 - dn * m0
        tan[i, 1] = e1 - dn * m1
        tan[i, 2] = e2 - dn * m2
    e_t = mt(tan, R_d) if own else tan @ R_d.T
    kph, kdh = c[10], c[11]
    for i in range(n):
        for k in range(3):
            f_w[i, k] = fw[i, k]
            fh = kph * e_t[i, k] - kdh * vrel_w[i, k]
            thrust[i, k] = (fw[i, k] + m_a * o2[1, k]) + fh
    lim, some = B[3], False  # (control_kernels.thrust_norms at B[3] = max thrust x (1 + 1e-9))
    for i in range(n):
        x0, x1, x2 = thrust[i, 0], thrust[i, 1], thrust[i, 2]
        v = np.sqrt(((0.0 + x0 * x0) + x1 * x1) + x2 * x2)
        norm[i] = v
        clipped[i] = v > lim
        some = some or v > lim
    return 3 if some else 0


def layout(n: int, k: int) -> tuple[int, ...]:
    """B's offsets for n agents and k basis rows: (c, vee, inertia, Z, Za, Sf, Sa, K, L, vz, size); B[0] = k,
    B[1] = 1 where vz's transpose is stored (vz F-contiguous), 0 where vz is; B[2] which products are
    written out (module docstring: 0 none, 1, 2, 3); B[3] the thrust limit of the norms' test (max thrust x (1 + 1e-9))."""
    def pad(x):
        return (x + 7) // 8 * 8
    oc = 8
    ov = oc + pad(72 + 4 * n)
    oi = ov + 32
    oZ = oi + 16
    oZa = oZ + pad(3 * n * n)
    oSf = oZa + pad(3 * n)
    oSa = oSf + pad(18 * n * n)
    oK = oSa + pad(18 * n)
    oL = oK + pad(27 * n)
    ovz = oL + pad(10 + 3 * n + k)
    return oc, ov, oi, oZ, oZa, oSf, oSa, oK, oL, ovz, ovz + 9 * k
