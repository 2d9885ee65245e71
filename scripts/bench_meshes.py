"""Load time of the bundled real meshes (and a 100k-face Deep Space 1) through load_debris
(orientation repair, voxel-fill mass properties, thin parts), against plain trimesh loading
of the same file measured in the same run.

    python scripts/bench_meshes.py [--json]
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from graspdebris.config import load_config
from graspdebris.geometry import load_debris
from graspdebris.geometry.repair import face_parts
from graspdebris.resources import data_dir

MESHES = [
    ("orbiter_LDEF.obj", "m", {}),
    ("orbiter_Atlantis_SRB.obj", "m", {}),
    ("orbiter_Atlantis_tank.obj", "m", {}),
    ("wikimedia_Deep_Space_1.stl", "m", {}),
    ("nasa_NPP_16.stl", "mm", {"size": 9.0, "thin_thickness": 0.1}),
]


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--no-100k", action="store_true", help="skip the 100k-face mesh")
    args = ap.parse_args()
    base = load_config()
    models = data_dir("models") / "debris"
    paths = [(models / n, u, o) for n, u, o in MESHES]
    tmp = Path(tempfile.mkdtemp())
    if not args.no_100k:
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "unit"))
        from test_real_meshes import _subdivided_ds1

        big = tmp / "ds1_100k.stl"
        _subdivided_ds1(big)
        paths.append((big, "m", {}))
    rows = []
    for path, units, over in paths:
        cfg = base.with_overrides({"debris": over}) if over else base
        plain = best_of(lambda: trimesh.load(str(path), force="mesh"))
        full = best_of(lambda: load_debris(path, cfg, units), repeat=1 if "100k" in path.name else 3)
        d = load_debris(path, cfg, units)
        a = d.mesh.area_faces
        rows.append({
            "mesh": path.name, "faces": len(d.mesh.faces), "parts": int(face_parts(d.mesh).max()) + 1,
            "watertight": bool(d.mesh.is_watertight), "mass_method": d.mass_method,
            "center_of_mass": np.round(d.center_of_mass, 3).tolist(),
            "thin_area_fraction": round(float(a[d.thin_faces].sum() / a.sum()), 3),
            "load_debris_s": round(full, 3), "trimesh_load_s": round(plain, 4),
            "ratio": round(full / plain, 1),
        })
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if args.json:
        print(json.dumps({"meshes": rows, "max_rss_mb": round(rss)}, indent=2))
    else:
        for r in rows:
            print(f"{r['mesh']:<28} {r['faces']:>7} faces {r['parts']:>5} parts  load_debris {r['load_debris_s']:7.3f} s"
                  f"  trimesh.load {r['trimesh_load_s']:7.4f} s  ratio {r['ratio']:>6}  thin {r['thin_area_fraction']:.3f}"
                  f"  {r['mass_method']}")
        print(f"peak RSS {rss:.0f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
