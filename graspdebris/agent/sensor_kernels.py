"""Compiled float passes of the sensor models (:mod:`graspdebris.agent.sensors`,
:mod:`graspdebris.sim.sensed`) per control tick (:mod:`graspdebris.jit`'s rules).

Each kernel is the Python path's floating-point operations in its order, on floats read from
arrays and written into arrays the caller allocates; the standard normal samples are the same
rows of the same generator blocks (drawn by the caller, in the Python path's order: the random
stream does not change); ``einsum`` stays with the caller, in numpy, and so do matrix products but in :func:`seen_step`.

* :func:`navigation_step`: the navigation error's Gauss-Markov step, the noisy solution of now
  and the propagation of the one ``age`` s old (:meth:`Sensors.navigation`);
* :func:`rate_noise`: each gyro's rate (:meth:`Sensors.attitude`), (w + bias) + sigma z;
* :func:`add_noise`: a + sigma z (a pad's force sensor, the debris's angular acceleration);
* :func:`biased_noise`: a + (bias + sigma z) (the debris's acceleration from the
  accelerometers' mean, :meth:`SensorSensing.debris_acceleration`);
* :func:`delta_v_step`: a burn's dv with its integrated accelerometer error (:meth:`SensorSensing.delta_v`);
* :func:`seen_step`: :func:`navigation_step` and :func:`rate_noise` with their callers' matrix
  products in one pass (the products on contiguous operands: numpy's BLAS calls, the same bits);
* :func:`presence`: the pads' mean sensed normal force over the last k readings against the
  threshold (:meth:`SensorSensing.pads_in_contact`).
* :func:`sensed_tick`: :meth:`SensorSensing.observe`'s readings after the kinematics (the dv, the
  pads' presence, the debris' accelerations) in one pass.

:func:`seen_step`'s 3 x 3 products are BLAS calls or, where :func:`seen_fused_matches` finds it
gives their bits on the machine, OpenBLAS's own arithmetic (fused multiply-adds over k from 0.0,
as agent/actuator_kernels.py's; :func:`fused_seen_step` gives the kernel).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..jit import awkward_floats, kernel, same_bits, with_fma


@kernel
def navigation_step(e, phi, kick, z, p, bias, v, w, old, age, accel, has_accel, out):
    """e (12,) the navigation error, in place: e phi + kick z (z (12,) the stream's sample);
    out (4, 3, 3): out[3] rows the solution of now (p + bias + e[3:6], v + e[6:9], w + e[9:]),
    out[0] the rotation of e[:3], out[1] that of old's rate x age, out[2] rows: old's position,
    velocity and rate propagated by age (old (3, 3) the rows of the solution age s ago: may be
    out[3] itself) with accel (3,) where has_accel. The rotations:
    :func:`graspdebris.agent.sensors._rotation`'s floats."""
    for i in range(12):
        e[i] = e[i] * phi
    for i in range(12):
        e[i] = e[i] + kick[i] * z[i]
    sol = out[3]
    for i in range(3):
        sol[0, i] = p[i] + bias[i] + e[3 + i]
        sol[1, i] = v[i] + e[6 + i]
        sol[2, i] = w[i] + e[9 + i]
    for m in range(2):
        if m == 0:
            x, y, zz = e[0], e[1], e[2]
        else:
            x, y, zz = old[2, 0] * age, old[2, 1] * age, old[2, 2] * age
        t2 = x * x + y * y + zz * zz
        if t2 < 1e-24:
            a, b = 1.0, 0.5
        else:
            t = math.sqrt(t2)
            if math.isinf(t):  # (math.sin's and cos's domain error in Python)
                raise ValueError("math domain error")
            a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
        bxy, bxz, byz = b * x * y, b * x * zz, b * y * zz
        R = out[m]
        R[0, 0], R[0, 1], R[0, 2] = 1.0 - b * (y * y + zz * zz), bxy - a * zz, bxz + a * y
        R[1, 0], R[1, 1], R[1, 2] = bxy + a * zz, 1.0 - b * (x * x + zz * zz), byz - a * x
        R[2, 0], R[2, 1], R[2, 2] = bxz - a * y, byz + a * x, 1.0 - b * (x * x + y * y)
    q = out[2]
    if has_accel:
        h = 0.5 * age
        for i in range(3):
            vi, ai = old[1, i], accel[i]
            q[0, i] = old[0, i] + (vi + h * ai) * age
            q[1, i] = vi + ai * age
            q[2, i] = old[2, i]
    else:
        for i in range(3):
            vi = old[1, i]
            q[0, i] = old[0, i] + vi * age
            q[1, i] = vi
            q[2, i] = old[2, i]


@kernel
def rate_noise(w, bias, sigma, z, out):
    """out (n, 3) = (w + bias) + sigma z."""
    for i in range(w.shape[0]):
        for j in range(3):
            out[i, j] = (w[i, j] + bias[i, j]) + sigma * z[i, j]


@kernel
def add_noise(a, sigma, z, out):
    """out = a + sigma z, (3,) or (n, 3) (flattened alike: C-ordered z and out)."""
    if a.ndim == 1:
        for i in range(a.shape[0]):
            out[i] = a[i] + sigma * z[i]
    else:
        for i in range(a.shape[0]):
            for j in range(a.shape[1]):
                out[i, j] = a[i, j] + sigma * z[i, j]


@kernel
def biased_noise(a, bias, sigma, z, out):
    """out (3,) = a + (bias + sigma z)."""
    for i in range(3):
        out[i] = a[i] + (bias[i] + sigma * z[i])


@kernel
def delta_v_step(truth, err, bias, sigma, z, dt, out):
    """err (3,) in place: zeroed where truth (3,) is all zero (a phase starts; NaN is not
    zero), then err + (bias + sigma z) dt; out (3,) = truth + err."""
    if not (truth[0] != 0.0 or truth[1] != 0.0 or truth[2] != 0.0):
        for i in range(3):
            err[i] = 0.0
    for i in range(3):
        err[i] = err[i] + (bias[i] + sigma * z[i]) * dt
    for i in range(3):
        out[i] = truth[i] + err[i]


@kernel
def presence(normals, row, reading, threshold, out):
    """normals (k, n) the ring of the last k normal forces: its row ``row`` = reading (n,); out
    (n,) bool: the rows' sum (from 0.0, in row order: np.add.reduce along axis 0) / k > threshold."""
    k, n = normals.shape
    for c in range(n):
        normals[row, c] = reading[c]
    for c in range(n):
        s = 0.0
        for r in range(k):
            s = s + normals[r, c]
        out[c] = s / k > threshold


def _fma(a, b, c):  # pragma: no cover (replaced by numba's fused multiply-add: fused_seen_step)
    raise RuntimeError("a compiled kernel's fused multiply-add")


def fused_seen_step():
    """The compiled :func:`seen_step` with this module's ``_fma`` numba's fused multiply-add
    (llvm.fma: a * b + c rounded once), or None (no numba, GRASPDEBRIS_NO_JIT); as
    agent/actuator_kernels.py's ``fused_tick``."""
    return with_fma(globals(), seen_step)


@kernel
def seen_step(e, consts, z, star, zg, R_d, p_d, v_d, w_d, R_a, w_a, accel, old_R, old_sol, fresh, age, buf,
              fused=False):
    """:meth:`Sensors.navigation` (compiled: navigation_step and its products) and
    :meth:`Sensors.attitude` in one pass, the products inside on contiguous operands (numpy's
    BLAS calls): e (12,) the navigation error, in place; consts: kick (12), phi, the position
    bias (3), the gyros' sigma, the attitude bias' rotation (9, rows), the gyros' biases (3 n);
    z (12,), star (n, 3, 3), zg (n, 3) the streams' samples; the truth R_d (3, 3), p_d, v_d, w_d
    (3,), R_a (n, 3, 3), w_a (n, 3); accel (3,) or None; old_R, old_sol the solution age s ago
    (``fresh``: none, the one of now is). buf (12 + 4 n, 3) rows: the rotation of now, its
    solution (p, v, w), the debris' rotation seen, its p, v, w seen, each agent's rotation
    seen (3 rows), their rates seen. ``fused``: the 3 x 3 products as OpenBLAS's own arithmetic,
    each entry fused multiply-adds over k from 0.0, no BLAS call (where :func:`seen_fused_matches`
    finds them the BLAS calls' bits on the machine)."""
    n = R_a.shape[0]
    phi = consts[12]
    for i in range(12):
        e[i] = e[i] * phi
    for i in range(12):
        e[i] = e[i] + consts[i] * z[i]
    for i in range(3):
        buf[3, i] = p_d[i] + consts[13 + i] + e[3 + i]
        buf[4, i] = v_d[i] + e[6 + i]
        buf[5, i] = w_d[i] + e[9 + i]
    if fresh:
        old_w0, old_w1, old_w2 = buf[5, 0], buf[5, 1], buf[5, 2]
    else:
        old_w0, old_w1, old_w2 = old_sol[2, 0], old_sol[2, 1], old_sol[2, 2]
    rots = np.empty((2, 3, 3))
    for m in range(2):
        if m == 0:
            x, y, zz = e[0], e[1], e[2]
        else:
            x, y, zz = old_w0 * age, old_w1 * age, old_w2 * age
        t2 = x * x + y * y + zz * zz
        if t2 < 1e-24:
            a, b = 1.0, 0.5
        else:
            t = math.sqrt(t2)
            if math.isinf(t):  # (math.sin's and cos's domain error in Python)
                raise ValueError("math domain error")
            a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
        bxy, bxz, byz = b * x * y, b * x * zz, b * y * zz
        R = rots[m]
        R[0, 0], R[0, 1], R[0, 2] = 1.0 - b * (y * y + zz * zz), bxy - a * zz, bxz + a * y
        R[1, 0], R[1, 1], R[1, 2] = bxy + a * zz, 1.0 - b * (x * x + zz * zz), byz - a * x
        R[2, 0], R[2, 1], R[2, 2] = bxz - a * y, byz + a * x, 1.0 - b * (x * x + y * y)
    B = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            B[r, c] = consts[17 + 3 * r + c]
    if fused:
        RB = np.empty((3, 3))
        now = np.empty((3, 3))
        turn = np.empty((3, 3))
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for q in range(3):
                    acc = _fma(rots[0, r, q], B[q, c], acc)
                RB[r, c] = acc
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for q in range(3):
                    acc = _fma(RB[r, q], R_d[q, c], acc)
                now[r, c] = acc
        for r in range(3):
            for c in range(3):
                acc = 0.0
                for q in range(3):
                    acc = _fma(rots[1, r, q], (now[q, c] if fresh else old_R[q, c]), acc)
                turn[r, c] = acc
    else:
        now = np.dot(np.dot(rots[0], B), R_d)
        turn = np.dot(rots[1], now) if fresh else np.dot(rots[1], old_R)
    for r in range(3):
        for c in range(3):
            buf[r, c] = now[r, c]
            buf[6 + r, c] = turn[r, c]
    for i in range(3):  # (the old solution's rows read before the new rows are written: buf's own where fresh)
        if fresh:
            op, ov, ow = buf[3, i], buf[4, i], buf[5, i]
        else:
            op, ov, ow = old_sol[0, i], old_sol[1, i], old_sol[2, i]
        if accel is None:
            buf[9, i] = op + ov * age
            buf[10, i] = ov
        else:
            ai = accel[i]
            buf[9, i] = op + (ov + (0.5 * age) * ai) * age
            buf[10, i] = ov + ai * age
        buf[11, i] = ow
    sigma = consts[16]
    for j in range(n):
        if fused:
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(star[j, r, q], R_a[j, q, c], acc)
                    buf[12 + 3 * j + r, c] = acc
        else:
            Rj = np.dot(star[j], R_a[j])
            for r in range(3):
                for c in range(3):
                    buf[12 + 3 * j + r, c] = Rj[r, c]
        for c in range(3):
            buf[12 + 3 * n + j, c] = (w_a[j, c] + consts[26 + 3 * j + c]) + sigma * zg[j, c]


@functools.cache
def seen_fused_matches(n: int, draws: int = 400) -> bool:
    """:func:`seen_step` with ``fused`` gives the BLAS calls' bits for n agents on this machine:
    the buffer and the navigation error on random readings (many magnitudes, signed zeros, inf
    and NaN; fresh and aged solutions, with and without an acceleration); False without numba."""
    k = fused_seen_step()
    if k is None:
        return False
    rng = np.random.default_rng(20261228 + n)
    for d in range(draws):
        def rows(*shape):
            return awkward_floats(rng, shape, d % 4 == 0)

        e, consts = rng.standard_normal(12) * 1e-3, np.concatenate([rows(12), [0.9], rows(4), rows(9), rows(3 * n)])
        args = (consts, rows(12) * 1e-3, rows(n, 3, 3), rows(n, 3), rows(3, 3), rows(3), rows(3), rows(3),
                rows(n, 3, 3), rows(n, 3), None if d % 2 else rows(3), rows(3, 3), rows(3, 3) * 1e-3, d % 3 == 0,
                0.1 * (d % 5))
        outs = []
        for fused in (True, False):
            ee, buf = e.copy(), np.empty((12 + 4 * n, 3))
            try:
                k(ee, *args, buf, fused)
            except ValueError:  # (a domain error: the same for both, nothing to compare)
                outs.append((np.zeros(1),))
                continue
            outs.append((ee, buf))
        for a, b in zip(*outs):
            if not same_bits(a, b):
                return False
    return True


@kernel
def sensed_presence(force, sigma, z, axes, normals, row, threshold, out):
    """:meth:`SensorSensing.pads_in_contact`'s pass in one: each pad's sensed force (force (n, 3)
    + sigma z, :func:`add_noise`), its normal component along its axis (axes (n, 3), any
    strides: ``np.einsum("nd,nd->n")``'s sum, from 0.0 in d order, then added to the output's
    0.0) into the ring's row ``row``, then :func:`presence`'s test into out (n,) bool."""
    k, n = normals.shape
    for c in range(n):
        s = 0.0
        for d in range(3):
            s += (force[c, d] + sigma * z[c, d]) * axes[c, d]
        normals[row, c] = 0.0 + s
    for c in range(n):
        s = 0.0
        for r in range(k):
            s = s + normals[r, c]
        out[c] = s / k > threshold


@kernel
def sensed_tick(dv_truth, has_dv, dv_err, force, rot, normals, row, linear, angular, consts, z_dv, z_f, z_a, z_w,
                out, pads):
    """:meth:`SensorSensing.observe`'s readings after the kinematics, in one pass, in the order
    of the calls it replaces: where ``has_dv``, :func:`delta_v_step` (dv_truth (3,), dv_err (3,)
    in place, z_dv) into out[0]; :func:`sensed_presence` (force (n, 3), the push axes rot[:, :, 2]
    of rot (n, 3, 3), the ring ``normals`` (k, n) and its row, z_f) into pads (n,) bool;
    :func:`biased_noise` (linear (3,), z_a) into out[1]; :func:`add_noise` (angular (3,), z_w)
    into out[2]. consts: the accelerometers' mean bias (3) and sigma, tick_dt, the force noise,
    the presence threshold, the angular acceleration's sigma."""
    sigma, dt = consts[3], consts[4]
    if has_dv:
        if not (dv_truth[0] != 0.0 or dv_truth[1] != 0.0 or dv_truth[2] != 0.0):
            for i in range(3):
                dv_err[i] = 0.0
        for i in range(3):
            dv_err[i] = dv_err[i] + (consts[i] + sigma * z_dv[i]) * dt
        for i in range(3):
            out[0, i] = dv_truth[i] + dv_err[i]
    fs, threshold = consts[5], consts[6]
    k, n = normals.shape
    for c in range(n):
        s = 0.0
        for d in range(3):
            s += (force[c, d] + fs * z_f[c, d]) * rot[c, d, 2]
        normals[row, c] = 0.0 + s
    for c in range(n):
        s = 0.0
        for r in range(k):
            s = s + normals[r, c]
        pads[c] = s / k > threshold
    for i in range(3):
        out[1, i] = linear[i] + (consts[i] + sigma * z_a[i])
    rs = consts[7]
    for i in range(3):
        out[2, i] = angular[i] + rs * z_w[i]
