"""Where a control tick's time goes: per-part times of the LDEF-4 servicer burn.

    python scripts/tick_parts.py [--seconds 30] [--ideal]

The scene is ``scripts/bench_validate.py --servicer``'s LDEF-4 (the ring formation, the servicer's
thrusters, wheels, tanks and sensors; ``--ideal``: the ideal free flyer with perfect knowledge)
after its approach and squeeze; a burn at 0.8 of the formation's largest acceleration is flown
twice from the same state and the second run is timed. Each part's time is inclusive (a part
that calls another counts it too) and measured by wrapping the method (about 0.5 us a call of
the wrappers' own). Printed per control tick, with MuJoCo's step for scale: the controller's
overhead target (bench_validate.py, <= 2 x physics) is the non-physics part at or under it.
"""

from __future__ import annotations

import argparse
import collections
import functools
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts")]

import graspdebris.sim.flight as flight  # noqa: E402
import graspdebris.sim.stepping as stepping  # noqa: E402
from bench_validate import LDEF, squeezed_sim  # noqa: E402
from graspdebris.sim.validate import _ramp  # noqa: E402

spent: collections.Counter = collections.Counter()
calls: collections.Counter = collections.Counter()


def timed(owner, name: str, label: str | None = None) -> None:
    """Replace ``owner.name`` by a wrapper that adds its time to ``spent[label]``."""
    f = getattr(owner, name, None)
    if f is None:
        return
    label = label or f"{getattr(owner, '__name__', owner)}.{name}"

    @functools.wraps(f)
    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            spent[label] += time.perf_counter() - t
            calls[label] += 1

    setattr(owner, name, wrapper)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0] + " Each part's inclusive time per control "
                                 "tick, MuJoCo's step for scale.", formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds of the timed burn (its 1 s ramp "
                    "re-solves the authority's LPs: shorter burns read higher)")
    ap.add_argument("--ideal", action="store_true", help="the ideal free flyer with perfect knowledge")
    a = ap.parse_args()
    sim, _ = squeezed_sim(LDEF, 4, 9700.0, servicer=not a.ideal)
    parts = [(type(sim.controller), ("hold_command", "attitude_torques")),
             (type(sim.stepper), ("advance", "kinematics", "apply", "cw_accelerations", "cw_debris")),
             (type(sim.sensing), ("observe", "kinematics", "pads_in_contact", "delta_v", "debris_acceleration",
                                  "debris_angular_acceleration")),
             (type(sim.contact_query), ("presence",)), (type(sim), ("_apply",)), (flight, ("_tick_end", "saturate_norm"))]
    if sim.allocator is not None:
        parts.append((type(sim.allocator), ("__call__", "resolve", "authority")))
    if sim.thrusters is not None:
        parts += [(type(sim.thrusters), ("__call__",)), (type(sim.thrusters.act), ("__call__",))]
    for owner, names in parts:
        for name in names:
            timed(owner, name)
    timed(stepping.mujoco, "mj_step", "mujoco.mj_step (physics)")
    R = sim.kinematics().debris_rotation
    accel = 0.8 * sim.alloc.lp.max_acceleration(sim.debris_mass, np.array([0.0, 1.0, 0.0]) @ R, 0.5)[0]
    saved = sim.save()

    def burn():
        sim.restore(saved)
        sim.run_phase("burn1", a.seconds, "hold", accel=_ramp(accel, 1.0, None), f_min=0.5, thrusting=True,
                      rehold=True)

    burn()  # warm: the LP's first solves, the caches
    spent.clear()
    calls.clear()
    t0 = time.perf_counter()
    burn()
    wall = time.perf_counter() - t0
    ticks = a.seconds / sim.stepper.tick_dt
    physics = spent["mujoco.mj_step (physics)"]
    print(f"LDEF-4 {'ideal' if a.ideal else 'servicer'} burn, {a.seconds:g} s: {1e6 * wall / ticks:.0f} us a control tick, "
          f"physics {1e6 * physics / ticks:.0f} us, the rest {1e6 * (wall - physics) / ticks:.0f} us "
          f"(overhead {wall / max(physics, 1e-12):.2f} x physics)")
    for label, s in spent.most_common():
        print(f"  {label:<48} {1e6 * s / ticks:7.1f} us a tick  ({calls[label] / ticks:.2f} calls)")


if __name__ == "__main__":
    main()
