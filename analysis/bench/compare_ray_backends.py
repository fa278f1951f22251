"""The segment test of a Result's re-evaluation, two ways: the instance's own ray caster
(the backend that built it, open3d where it loads) and :class:`SegmentTester` (Embree
through embreex directly, what the re-evaluation uses): every pair a camera has in view,
over every pose of each instance, the count blocked by each and how many differ.

    python analysis/bench/compare_ray_backends.py car-M car-S dozer
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cpo
from cpo.generators.field_of_view import cameras_in_view
from cpo.generators.raycast import SegmentTester
from cpo.generators.rules import camera_arrays, rule_of


def compare(name: str) -> str:
    inst = cpo.instance(name)
    rule = rule_of(inst)
    if not hasattr(rule, "caster"):
        return f"{name}: not a ray-cast instance (profile {inst.meta.get('profile')})"
    arr = camera_arrays(inst.cameras(range(inst.n_poses)))
    view, right, up = (np.ascontiguousarray(x) for x in rule.frames(arr))
    pos, pts = np.ascontiguousarray(arr["position"]), rule.points
    cc, jj = np.nonzero(cameras_in_view(pos, view, right, up, pts, rule.camera.as_array()))
    t = time.perf_counter()
    a = rule.caster.segment_blocked(pos[cc], pts[jj])
    ta = time.perf_counter() - t
    t = time.perf_counter()
    b = SegmentTester(*inst.vehicle).segment_blocked(pos[cc], pts[jj])
    tb = time.perf_counter() - t
    return (
        f"{name}: {len(cc):,} segments; {rule.caster.backend}: {int(a.sum()):,} blocked ({ta:.2f} s); "
        f"embreex: {int(b.sum()):,} blocked ({tb:.2f} s); differ: {int((a != b).sum())}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("instances", nargs="+", help="catalog names of ray-cast instances (physical, scene)")
    for name in ap.parse_args(argv).instances:
        print(compare(name), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
