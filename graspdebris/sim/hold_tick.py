"""The controller's compiled hold tick (sim/hold_kernels.py's ``hold_tick``) with its packed
constants, and the check that its written-out 3 x 3 products give the BLAS calls' bits here."""

from __future__ import annotations

import functools

import numpy as np

from ..jit import awkward_floats, same_bits
from .hold_kernels import VEE9_T, fused_hold_tick, layout
from .limited import AUTHORITY_USE, PUSH_RESERVE


class HoldTick:
    """The controller's compiled hold tick: ``hold_tick`` with its packed constants (None from
    :meth:`make` where numba is not in use). Called with the tick's inputs and the controller's
    state; -> (status, X (2n + 3, 3): the thrust, the forces (world) then o2, the thrust's norms (n,),
    which are past the limit (n,)) as ``hold_tick`` answers."""

    def __init__(self, k, n: int, mass: float, debris_mass: float, inertia: np.ndarray, gains, alpha: float,
                 max_thrust: float):
        self._k, self.n = k, n
        self.max_thrust, self._lim = max_thrust, max_thrust * (1 + 1e-9)  # (compiled_saturate_norm's limit)
        self._own = hold_products(n)  # the products written out (B[2])
        self._head = [float(debris_mass), float(mass), PUSH_RESERVE, AUTHORITY_USE]
        self._tail = [alpha, mass * gains.kp_hold, mass * gains.kd_hold]
        self._inertia = np.ascontiguousarray(inertia, float)
        self._key: tuple = (None, None, None, None)  # (L, limited, authority entries) B was made for
        self._B = self._maps = self._pk = None  # the packed constants (layout), for the allocator's maps and pack
        self._all = np.ones(n, bool)
        self._ref = None  # the last tick's attitude reference (C-contiguous)

    @classmethod
    def make(cls, n: int, mass: float, debris_mass: float, inertia: np.ndarray, gains, alpha: float,
             max_thrust: float) -> "HoldTick | None":
        k = fused_hold_tick()  # (one agent: numpy's products of its 1-row matrices are not taken in a kernel)
        if k is None or n < 2:
            return None
        from numba.core.errors import TypingError

        out = cls(k, n, mass, debris_mass, inertia, gains, alpha, max_thrust)
        out._typing_error = TypingError
        return out

    def _pack(self, pk: tuple, limited: tuple, sides: tuple) -> np.ndarray:
        """c: the controller's (debris mass, agent mass, PUSH_RESERVE, AUTHORITY_USE, the limited
        gains kp, kd attitude, kp, kd position, has_reserve, alpha, m kp_hold, m kd_hold), the
        authority's reuse (its squared distance, then per slot: in use, f_min, forces), whether no
        reserve is in use, the allocator's (reuse and basis tolerances, cone, thruster limits,
        agent mass, wrench weights, pz), the wrench limit's sides (4 x 6), the contact directions
        (3n) and normal limits (n)."""
        (auth, res), kp_a, kd_a, kp_p, kd_p = limited[:5]
        ac = pk[8]
        assert len(ac) == 19 + 4 * self.n and len(pk[5]) == 6  # (allocator.fused_pack's layout; six pairs an agent)
        slots = []
        for at, obj in ((pk[9], auth), (pk[10], res)):
            if at is None or at[3] is not obj:
                slots += [0.0] * 8
            else:
                slots += [1.0, float(at[2]), *at[4]]
        return np.concatenate((self._head, [kp_a, kd_a, kp_p, kd_p, 1.0 if sides[1] else 0.0], self._tail, ac[:1], slots,
                               [1.0 if res is None else 0.0], ac[1:19], sides[0].ravel(), ac[19:]))

    def _build(self, pk: tuple, limited: tuple, sides: tuple) -> None:
        """B for the allocator's pack pk and the controller's authority (limited, sides): the
        constant maps once (again where the basis rows change in number), c, then the last LP's."""
        n, (L, K, vz) = self.n, pk[:3]
        k = vz.shape[1]
        oc, ov, oi, oZ, oZa, oSf, oSa, oK, oL, ovz, size = layout(n, k)
        B, (L0, lim0, at0, at1) = self._B, self._key
        fresh = B is None or int(B[0]) != k or pk[3] is not self._maps
        if fresh:
            buf = np.zeros(size + 8)  # from a 64-byte boundary
            start = (-buf.ctypes.data // 8) % 8
            B = buf[start:start + size]
            B[0], B[2], B[3] = k, float(self._own), self._lim
            B[ov:ov + 27], B[oi:oi + 9] = VEE9_T.ravel(), self._inertia.ravel()
            Sf, Sa, _, Z, Za = pk[3:8]
            B[oZ:oZ + Z.size], B[oZa:oZa + Za.size] = Z.ravel(), Za.ravel()
            B[oSf:oSf + Sf.size], B[oSa:oSa + Sa.size] = Sf.ravel(), Sa.ravel()
            self._B, self._maps = B, pk[3]
        if fresh or limited is not lim0 or pk[9] is not at0 or pk[10] is not at1:
            c = self._pack(pk, limited, sides)
            B[oc:oc + len(c)] = c
        if fresh or L is not L0:
            B[oK:oK + K.size], B[oL:oL + L.size] = K.ravel(), L
            f_order = not vz.flags.c_contiguous
            B[1] = 1.0 if f_order else 0.0
            B[ovz:ovz + vz.size] = vz.T.ravel() if f_order else vz.ravel()
        self._key = (L, limited, pk[9], pk[10])
        self._pk = pk

    def __call__(self, kin, a_w, f_min, R_ref, pos_ref, present, cw_debris, accel_world, r, force_accel, grasp,
                 allocator, limited, sides) -> tuple:
        fp = getattr(allocator, "fused_pack", None)  # (FormationAllocator's; None: another allocator)
        pk = None if fp is None else fp()
        if pk is None or limited[5] is None:
            return 1, None, None, None
        if pk is not self._pk or limited is not self._key[1]:
            self._build(pk, limited, sides)
        R_d, n = kin.debris_rotation, self.n
        X, norm, clipped = np.empty((2 * n + 3, 3)), np.empty(n), np.empty(n, np.bool_)
        p_d = kin.debris_position
        try:
            if not (R_d.flags.c_contiguous and (R_ref is self._ref or R_ref.flags.c_contiguous) and a_w.flags.c_contiguous):
                return 1, None, None, None  # (the products' operands as numpy has them: contiguous ones only)
            self._ref = R_ref  # (the same reference the next tick: C-contiguous still, no flags to ask)
            st = self._k(R_d, kin.debris_rate, p_d, kin.debris_velocity, a_w, R_ref,
                         p_d if pos_ref is None else np.asarray(pos_ref, float), pos_ref is not None, f_min, accel_world,
                         cw_debris, kin.pad_body, kin.pad_velocity, grasp.hold_b, grasp.normal_b,
                         self._all if present is None else present, r, force_accel, self._B, X, norm, clipped)
        except (AttributeError, self._typing_error):  # a list, integers: the usual path (nothing written)
            return 1, None, None, None
        return st, X, norm, clipped


@functools.cache
def hold_fused_matches(n: int, draws: int = 400, mask: int = 1) -> bool:
    """``hold_tick`` with the products ``mask`` names written out (B[2] = mask: 1 the 3 x 3 ones, 2 the
    matrix-vector ones, 3 both) gives the BLAS calls' bits (B[2] = 0)
    for n agents on this machine: every output of both on random ticks through each branch (the
    position hold or none, the wrench limit's three ways, the LP's answer 2 and the norms' 3;
    many magnitudes, signed zeros, inf and NaN); False without the compiled kernel."""
    k = fused_hold_tick()
    if k is None or n < 2:
        return False
    rng = np.random.default_rng(20261225 + n)
    nb = 5
    oc, ov, oi, oZ, oZa, oSf, oSa, oK, oL, ovz, size = layout(n, nb)
    for d in range(draws):
        def rows(*shape, odd=d % 4 == 0):
            return awkward_floats(rng, shape, odd)

        B = rows(size, odd=False)
        B[0], B[1], B[3] = nb, float(d % 2), abs(B[3]) if d % 3 else np.inf
        c = B[oc:oc + 72 + 4 * n]
        c[0], c[2], c[3], c[8] = abs(c[0]) + 0.1, rng.uniform(0.1, 0.9), rng.uniform(0.5, 2.0), float(d % 2)
        c[12] = c[30] = c[31] = c[32] = np.inf
        c[13] = c[21] = 1.0
        c[14] = c[22] = B[oL] = -np.inf
        c[34] = np.inf if d % 5 else abs(c[34])
        c[48:72] = np.abs(c[48:72]) * (1.0 if d % 3 else 1e-6)
        c[72 + 3 * n:] = np.inf
        B[ov:ov + 27] = VEE9_T.ravel()
        ins = (rows(3, 3), rows(3), rows(3), rows(3), rows(3), rows(3, 3), rows(3), d % 2 == 1, -np.inf, rows(3),
               rows(3), rows(n, 3), rows(n, 3), rows(n, 3), rows(n, 3), np.ones(n, bool))
        r, fa = rows(3, odd=False), rows(3, odd=False)
        outs = []
        for own in (float(mask), 0.0):
            B[2] = own
            r_i, o = r.copy(), (np.zeros((2 * n + 3, 3)), np.zeros(n), np.zeros(n, bool))
            st = k(*ins, r_i, fa, B, *o)
            outs.append((float(st), r_i, *o))
        if not all(same_bits(a, b) for a, b in zip(*outs)):
            return False
    return True


def hold_products(n: int) -> int:
    """B[2] for n agents: the written-out products this machine's check finds BLAS's bits (3, 1, 2 or 0)."""
    for mask in (3, 1, 2):
        if hold_fused_matches(n, mask=mask):
            return mask
    return 0
