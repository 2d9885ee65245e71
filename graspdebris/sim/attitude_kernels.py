"""The attitude torques of every agent in one compiled call (graspdebris/jit.py):
:meth:`graspdebris.sim.controller.FormationController.attitude_torques`' products and pass.

``attitude_pass`` is ``vee_error(R_d @ Q, R_a)`` (sim/control.py: the three matrix products on
contiguous operands, numpy's BLAS calls: the same bits; or, where ``attitude_fused_matches`` finds
them the same on the machine, OpenBLAS's small-matrix arithmetic itself, fused multiply-adds over
k from 0.0, without a BLAS call per agent) followed by the float pass of
``reaction_torques.agent_torques_with_reaction`` (control_kernels.torques_with_reaction), or of ``agent_torques``
where no pad's reaction is fed forward, with the reaction's ``less`` (the thrust that is no pad's
reaction) formed in the kernel as the method forms it in numpy. :class:`AttitudeConstants` packs
what does not change from tick to tick (the gains, the lever, the agents' attitudes, the vee
matrix) once per controller.
"""

from __future__ import annotations

import numpy as np

import functools

from ..jit import awkward_floats, kernel, same_bits, with_fma

# kind: how the reaction's ``less`` is formed (sim/controller.py attitude_torques)
NO_REACTION = 0  # not holding, no pad touched: agent_torques (no + 0.0 on the rows)
LESS_STACK = 1  # holding, rider_accel a float: less = m_a stack_accel
LESS_STACK_RIDE = 2  # holding, rider_accel (n, 3): less = m_a (stack_accel + rider_accel)
LESS_GIVEN = 3  # less given, (1, 3) (one row for all) or (n, 3), in ``ride``

# sim/control.py's vee matrix on the row-major flattened 3 x 3: 0.5 (E[2,1]-E[1,2], E[0,2]-E[2,0], E[1,0]-E[0,1])
VEE_MATRIX = np.zeros((9, 3))
VEE_MATRIX[7, 0], VEE_MATRIX[5, 0] = 0.5, -0.5
VEE_MATRIX[2, 1], VEE_MATRIX[6, 1] = 0.5, -0.5
VEE_MATRIX[3, 2], VEE_MATRIX[1, 2] = 0.5, -0.5


def _fma(a, b, c):  # pragma: no cover (replaced by numba's fused multiply-add: fused_attitude_pass)
    raise RuntimeError("a compiled kernel's fused multiply-add")


def fused_attitude_pass():
    """The compiled ``attitude_pass`` with this module's ``_fma`` numba's fused multiply-add
    (llvm.fma: a * b + c rounded once), or None (no numba, GRASPDEBRIS_NO_JIT)."""
    return with_fma(globals(), attitude_pass)


@kernel(error_model="numpy")
def attitude_pass(R_d, R_a, w_a, w_d, thrust, sa, ride, touched, const, kind, all_on, fused):  # pragma: no cover
    """(n, 3) world torques. R_d (3, 3), R_a (n, 3, 3) contiguous; w_a (n, 3), w_d (3,) rates;
    thrust (n, 3); sa (3,) the stack acceleration; ride: (n, 3) rider accelerations or the given
    less ((1, 3) or (n, 3)), by ``kind``; touched (n,) bool (every row where all_on); const: kp, kd,
    lever, m_a, Q (n, 3, 3) flattened, the vee matrix (9, 3) flattened. The products: numpy's BLAS
    calls, or (``fused``) OpenBLAS's small-matrix arithmetic itself, each entry fused multiply-adds
    over k from 0.0 (``attitude_fused_matches`` checks it gives the BLAS calls' bits on the machine)."""
    n = R_a.shape[0]
    kp, kd, lever, m_a = const[0], const[1], const[2], const[3]
    Q = const[4 : 4 + 9 * n].reshape(n, 3, 3)
    vee = const[4 + 9 * n : 4 + 9 * n + 27].reshape(9, 3)
    RQ = np.empty((3, 3))
    E = np.empty((n, 9))
    for i in range(n):  # (R_d Q_i) R_a_i^T, row-major flattened
        if fused:
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(R_d[r, q], Q[i, q, c], acc)
                    RQ[r, c] = acc
            for r in range(3):
                for c in range(3):
                    acc = 0.0
                    for q in range(3):
                        acc = _fma(RQ[r, q], R_a[i, c, q], acc)
                    E[i, 3 * r + c] = acc
        else:
            np.dot(R_d, Q[i], RQ)
            np.dot(RQ, R_a[i].T, E[i].reshape(3, 3))
    if fused:  # vee_error
        e = np.empty((n, 3))
        for i in range(n):
            for c in range(3):
                acc = 0.0
                for q in range(9):
                    acc = _fma(E[i, q], vee[q, c], acc)
                e[i, c] = acc
    else:
        e = np.dot(E, vee)
    out = np.empty((n, 3))
    wdx, wdy, wdz = w_d[0], w_d[1], w_d[2]
    one = ride.shape[0] == 1
    for i in range(n):
        qx = kp * e[i, 0] - kd * (w_a[i, 0] - wdx)
        qy = kp * e[i, 1] - kd * (w_a[i, 1] - wdy)
        qz = kp * e[i, 2] - kd * (w_a[i, 2] - wdz)
        if kind == 0:
            out[i, 0], out[i, 1], out[i, 2] = qx, qy, qz
        elif all_on or touched[i]:
            if kind == 1:
                lx, ly, lz = m_a * sa[0], m_a * sa[1], m_a * sa[2]
            elif kind == 2:
                lx, ly, lz = m_a * (sa[0] + ride[i, 0]), m_a * (sa[1] + ride[i, 1]), m_a * (sa[2] + ride[i, 2])
            else:
                j = 0 if one else i
                lx, ly, lz = ride[j, 0], ride[j, 1], ride[j, 2]
            ax, ay, az = R_a[i, 0, 2] * lever, R_a[i, 1, 2] * lever, R_a[i, 2, 2] * lever
            bx, by, bz = thrust[i, 0] - lx, thrust[i, 1] - ly, thrust[i, 2] - lz
            out[i, 0] = qx + (ay * bz - az * by)
            out[i, 1] = qy + (az * bx - ax * bz)
            out[i, 2] = qz + (ax * by - ay * bx)
        else:
            out[i, 0] = qx + 0.0
            out[i, 1] = qy + 0.0
            out[i, 2] = qz + 0.0
    return out


class AttitudeTorques:
    """A controller's compiled attitude torques: ``attitude_pass`` (``k``) with its constants
    (``const``) for the controller's ``gains`` and ``agents`` (made again where either is
    replaced); ``row``: a (1, 3) stand-in for ``ride`` where the kind reads none."""

    def __init__(self, k, gains, agents):
        self.k, self.gains, self.agents = k, gains, agents
        Q = np.asarray(agents.attitudes, float)
        self.shape = (len(Q), 3)
        head = [agents.inertia * gains.kp_att, agents.inertia * gains.kd_att, agents.pad_offset + agents.pad_radius,
                agents.mass]
        self.const = np.concatenate([np.array(head, float), Q.ravel(), VEE_MATRIX.ravel()])
        self.row, self.zero = np.zeros((1, 3)), np.zeros(3)
        self.fused = attitude_fused_matches(len(Q))  # the products as fused multiply-adds (where they are BLAS's here)

    @classmethod
    def of(cls, ctrl) -> "AttitudeTorques | None":
        """For a FormationController; None where the pass is not compiled (no numba,
        GRASPDEBRIS_NO_JIT), or for one agent (numpy's (1, 9) @ (9, 3) is a matrix-vector
        product, another BLAS routine)."""
        k = fused_attitude_pass()
        if k is None or len(ctrl.agents.attitudes) < 2:
            return None
        return cls(k, ctrl.gains, ctrl.agents)

    def __call__(self, ctrl, kin, thrust, holding: bool, all_touched: bool):
        """``ctrl.attitude_torques(kin, thrust, holding, all_touched)`` compiled, or None where the
        operands are not the ones the kernel takes (strided rotations, another shape): the
        controller's own paths then."""
        if self.gains is not ctrl.gains or self.agents is not ctrl.agents:  # replaced: the constants again
            self.__init__(self.k, ctrl.gains, ctrl.agents)
        R_a, R_d = kin.agent_rotation, kin.debris_rotation
        if not (R_a.flags.c_contiguous and R_d.flags.c_contiguous and type(thrust) is np.ndarray
                and thrust.shape == self.shape and R_a.shape[0] == self.shape[0]):
            return None
        touched, sa = ctrl.grasp.touched, ctrl.stack_accel
        if holding and type(sa) is np.ndarray and sa.shape == (3,):
            # less = m_a stack_accel (rider_accel a float) or m_a (stack_accel + rider_accel)
            ride = ctrl.rider_accel
            if isinstance(ride, float):
                return self.k(R_d, R_a, kin.agent_rate, kin.debris_rate, thrust, sa, self.row, touched, self.const,
                              LESS_STACK, all_touched, self.fused)
            if type(ride) is np.ndarray and ride.shape == self.shape:
                return self.k(R_d, R_a, kin.agent_rate, kin.debris_rate, thrust, sa, ride, touched, self.const,
                              LESS_STACK_RIDE, all_touched, self.fused)
            less = self.agents.mass * (sa + ride)
        elif holding:
            ride = ctrl.rider_accel
            less = self.agents.mass * (sa if isinstance(ride, float) else sa + ride)
        elif not np.any(touched):
            return self.k(R_d, R_a, kin.agent_rate, kin.debris_rate, thrust, self.zero, self.row, touched, self.const,
                          NO_REACTION, False, self.fused)
        else:
            less = ctrl.approach_ride
        less = np.asarray(less, float)  # (as the controller's compiled path shapes it)
        less = less if less.ndim == 2 else np.full((1, 3), float(less)) if less.ndim == 0 else less.reshape(1, 3)
        return self.k(R_d, R_a, kin.agent_rate, kin.debris_rate, thrust, self.zero, less, touched, self.const,
                      LESS_GIVEN, holding and all_touched, self.fused)


@functools.cache
def attitude_fused_matches(n: int, draws: int = 400) -> bool:
    """``attitude_pass`` with ``fused`` gives the BLAS calls' bits for n agents on this machine (on
    random rotations, rates and thrusts with signed zeros, inf and NaN); False without numba."""
    k = fused_attitude_pass()
    if k is None:
        return False
    rng = np.random.default_rng(20261226 + n)
    for d in range(draws):
        def rows(*shape):
            return awkward_floats(rng, shape, d % 4 == 0)

        const = np.concatenate([rows(4), rows(9 * n), VEE_MATRIX.ravel()])
        args = (rows(3, 3), rows(n, 3, 3), rows(n, 3), rows(3), rows(n, 3), rows(3), rows(n, 3), rng.random(n) < 0.5,
                const, d % 4, d % 5 == 0)
        a, b = k(*args, True), k(*args, False)
        if not same_bits(a, b):
            return False
    return True
