"""A long differential sweep: the fast enumerator against the reference on random inputs.

    .venv/bin/python benchmarks/differential_sweep.py [--minutes 10] [--seed 0]

Draws random star-shaped or non-convex parts (5 to 10 edges, sometimes a hole or a
keep-out, sometimes an accessible-edge subset) and random kits (spacing, one or two
radii, sometimes bounded plates with a finite sigma_max), runs both enumerators and
compares key sets and pose sets (SPEC 3 identity). Prints one line per case and stops
at the first difference with the inputs that reproduce it. The CI tests cover a fixed
set of such cases; this covers many more, for as long as it is given.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from enumerator.fast import enumerate_fast  # noqa: E402
from enumerator.keys import Canonical  # noqa: E402
from enumerator.model import Part, parse_kit, parse_part  # noqa: E402
from enumerator.reference import enumerate_reference  # noqa: E402
from enumerator.result import collect  # noqa: E402
from fixvise.errors import InputError  # noqa: E402


def _poses(part: Part, cc: Canonical) -> dict[str, list[tuple[float, float, float]]]:
    out: dict[str, list[tuple[float, float, float]]] = {}
    o = part.centroid
    for k in range(len(cc)):
        th = float(cc.theta[k])
        ox = math.cos(th) * o[0] - math.sin(th) * o[1] + float(cc.x[k])
        oy = math.sin(th) * o[0] + math.cos(th) * o[1] + float(cc.y[k])
        out.setdefault(str(cc.key[k]), []).append((th, ox, oy))
    return out


def _differences(part: Part, fast: Canonical, ref: Canonical) -> list[str]:
    fk, rk = set(fast.key), set(ref.key)
    if fk != rk:
        return [f"keys only in fast: {sorted(fk - rk)[:3]}", f"only in ref: {sorted(rk - fk)[:3]}"]
    fp, rp = _poses(part, fast), _poses(part, ref)
    tol = part.tol
    bad = []
    for key, poses in rp.items():
        a, b = sorted(fp[key]), sorted(poses)
        if len(a) != len(b):
            bad.append(f"{key}: {len(a)} poses in fast, {len(b)} in reference")
            continue
        for (t1, x1, y1), (t2, x2, y2) in zip(a, b, strict=True):
            if (
                abs(math.remainder(t1 - t2, 2 * math.pi)) > tol.pose_theta
                or math.hypot(x1 - x2, y1 - y2) > tol.pose_pos
            ):
                bad.append(f"{key}: poses differ")
    return bad


def _case(rng: np.random.Generator) -> tuple[dict, dict]:
    n = int(rng.integers(5, 11))
    ang = np.linspace(0, 2 * math.pi, n, endpoint=False) + rng.uniform(-0.25, 0.25, n) * (
        2 * math.pi / n
    )
    rad = rng.uniform(0.45, 1.0, n) * rng.uniform(10.0, 15.0)
    outer = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]).round(3).tolist()
    part: dict = {"name": "sweep", "outer": outer}
    extra = rng.uniform()
    if extra < 0.15:
        part["holes"] = [[[-1.5, -1.5], [-1.5, 1.5], [1.5, 1.5], [1.5, -1.5]]]
    elif extra < 0.3:
        part["keepout"] = [[[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]]
    if rng.uniform() < 0.2:
        keep = rng.uniform(size=n) < 0.8
        part["accessible"] = [int(i) for i in np.flatnonzero(keep)] or [0, 1, 2, 3]
    sp = float(rng.uniform(7.0, 13.0))
    kit: dict = {"units": "mm", "lx": sp, "ly": sp * float(rng.choice([1.0, 1.0, 0.8]))}
    kit["radii"] = [2.0] if rng.uniform() < 0.7 else [1.5, 2.5]
    if rng.uniform() < 0.25:
        kit.update(nx=4, ny=4, sigma_min=sp, sigma_max=3.5 * sp)
    return part, kit


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    end = time.monotonic() + 60 * args.minutes
    cases = configs = 0
    while time.monotonic() < end:
        part_d, kit_d = _case(rng)
        try:
            part, kit = parse_part(part_d), parse_kit(kit_d)
        except InputError:
            continue  # a random draw that is not a valid part (self-touching, etc.)
        t0 = time.perf_counter()
        fast = collect(part, kit, enumerate_fast(part, kit))
        t1 = time.perf_counter()
        ref = collect(part, kit, enumerate_reference(part, kit))
        t2 = time.perf_counter()
        bad = _differences(part, fast, ref)
        cases += 1
        configs += len(ref)
        print(
            f"case {cases}: {len(part.edge_a)} edges, {len(ref)} configurations, "
            f"fast {t1 - t0:.2f} s, reference {t2 - t1:.1f} s, {'DIFFERENT' if bad else 'same'}",
            flush=True,
        )
        if bad:
            print(json.dumps({"part": part_d, "kit": kit_d}))
            print("\n".join(bad[:10]))
            return 1
    print(f"{cases} cases, {configs} configurations, all the same")
    return 0


if __name__ == "__main__":
    sys.exit(main())
