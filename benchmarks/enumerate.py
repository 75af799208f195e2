"""Enumeration benchmark: the fast enumerator against the reference, in one run.

    .venv/bin/python benchmarks/enumerate.py [--ref-timeout 600] [--quick]

Prints three tables (figures, not assertions):

1. every example part with the kits that suit it: fixtures, configurations,
   candidates pose-solved, candidates per configuration, seconds, configurations
   per second, and the time ratio against the reference on the same input (the
   reference runs in a subprocess and is given up after --ref-timeout seconds);
2. one part as the hole spacing shrinks with the radius fixed (the paper
   predicts counts growing about as spacing^-5);
3. random star-shaped parts with 6 to 48 edges (time per configuration);
4. (``--tables arcs``) the arc examples of ``examples/arcs`` with exact arcs, with
   their arcs as inaccessible chords (the behaviour before SPEC 9) and as a polygon
   twin of the same outline (arcs as a few accessible chords): fixtures,
   configurations, candidates pose-solved (both paths), CPU and wall seconds,
   configurations per CPU second, microseconds per configuration against the
   polygon twin's, and the reference's CPU seconds and ratio.

Each fast run is timed after a warm-up run of the same input, so numba's
compilation is not counted, and the fastest of --repeat timed runs is reported (on a
shared machine noise only adds time); the reference runs once and needs no warm-up.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from enumerator.fast import ItemStats, enumerate_fast  # noqa: E402
from enumerator.model import Kit, Part, build_part, parse_kit, parse_part  # noqa: E402
from enumerator.reference import enumerate_reference  # noqa: E402
from enumerator.result import collect, counts  # noqa: E402

SHARED = ROOT.parent / "shared" / "examples"
PAIRS = [
    # the project's own examples
    ("examples/parts/wedge.json", "examples/kits/metric-10.json"),
    ("examples/parts/lbracket.json", "examples/kits/metric-10.json"),
    ("examples/parts/plate-with-hole.json", "examples/kits/metric-10.json"),
    ("examples/parts/clip-inch.json", "examples/kits/inch-0.5.json"),
    ("examples/parts/lbracket.json", "examples/kits/metric-8-bounded.json"),
]
SHARED_PAIRS = [
    ("parts/bracket-41.json", "kits/metric-12.7.json"),
    ("parts/bracket-47.json", "kits/metric-12.7.json"),
    ("parts/bracket-53.json", "kits/metric-12.7.json"),
    ("parts/bracket-60.json", "kits/metric-12.7.json"),
    ("parts/adapter.json", "kits/metric-12.7.json"),
    ("parts/plate-with-keepout.json", "kits/metric-12.7.json"),
    ("parts/hexnut-m8.json", "kits/fine-6.json"),
    ("parts/adapter.json", "kits/fine-6.json"),
    ("parts/gluegun.json", "kits/inch-0.75.json"),
]


def _load(path: Path, kind: str) -> dict:
    return json.loads(path.read_text())


REPEAT = 3  # timed fast runs per input; the fastest is reported (noise only adds time)


def run_fast(part: Part, kit: Kit) -> tuple[dict, int, float]:
    part = part.in_units(kit.units)
    collect(part, kit, enumerate_fast(part, kit))  # warm-up (numba cache, imports)
    best = math.inf
    for _ in range(REPEAT):
        stats = ItemStats()
        t0 = time.perf_counter()
        cc = collect(part, kit, enumerate_fast(part, kit, stats))
        best = min(best, time.perf_counter() - t0)
    return counts(cc), stats.candidates, best


def _ref_worker(part_d: dict, kit_d: dict, q: mp.Queue) -> None:
    part, kit = parse_part(part_d), parse_kit(kit_d)
    part = part.in_units(kit.units)
    t0 = time.process_time()  # CPU seconds: the machine may be shared
    cc = collect(part, kit, enumerate_reference(part, kit))
    q.put((counts(cc), time.process_time() - t0, sorted({str(k) for k in cc.key})))


def run_reference(part_d: dict, kit_d: dict, timeout: float) -> tuple[dict, float, list] | None:
    q: mp.Queue = mp.Queue()
    p = mp.Process(target=_ref_worker, args=(part_d, kit_d, q))
    p.start()
    try:
        out = q.get(timeout=timeout)
    except Exception:
        out = None
    p.join(timeout=5)
    if p.is_alive():
        p.terminate()
    return out


def table_examples(ref_timeout: float, quick: bool, only: str | None = None) -> None:
    rows = [(ROOT / p, ROOT / k) for p, k in PAIRS]
    if SHARED.exists():
        rows += [(SHARED / p, SHARED / k) for p, k in SHARED_PAIRS]
    if only:
        rows = [r for r in rows if any(o in f"{r[0].stem}+{r[1].stem}" for o in only.split(","))]
    print("\n## Example parts with the kits that suit them\n")
    hdr = (
        "| part | kit | fixtures | type I | type II | configs | candidates | cand/config "
        "| fast s | configs/s | reference s | speed-up | same keys |"
    )
    print(hdr)
    print("|" + "---|" * 13)
    for pp, kp in rows:
        part_d, kit_d = _load(pp, "part"), _load(kp, "kit")
        part, kit = parse_part(part_d), parse_kit(kit_d)
        c, cand, secs = run_fast(part, kit)
        ref = None if quick else run_reference(part_d, kit_d, ref_timeout)
        if ref is None:
            rs, ratio, same = f"> {ref_timeout:.0f}" if not quick else "-", "-", "-"
        else:
            rc, rsec, rkeys = ref
            rs, ratio = f"{rsec:.1f}", f"{rsec / secs:.0f}x"
            fast_keys = sorted(
                {
                    str(k)
                    for k in collect(
                        part.in_units(kit.units),
                        kit,
                        enumerate_fast(part.in_units(kit.units), kit),
                    ).key
                }
            )
            same = "yes" if fast_keys == rkeys and rc == c else "NO"
        n = c["configurations"]
        print(
            f"| {part.name} | {kp.stem} | {c['fixtures']} | {c['type_i']} | {c['type_ii']} "
            f"| {n} | {cand} | {cand / max(n, 1):.1f} | {secs:.2f} | {n / secs:,.0f} "
            f"| {rs} | {ratio} | {same} |",
            flush=True,
        )


def table_spacing(quick: bool) -> None:
    part = parse_part(_load(ROOT / "examples/parts/lbracket.json", "part"))
    print("\n## lbracket, radius 2.0, spacing shrinking (counts ~ spacing^-5 expected)\n")
    print(
        "| spacing | fixtures | configs | candidates | cand/config | seconds | configs/s "
        "| fixtures ratio vs previous | (spacing ratio)^-5 |"
    )
    print("|" + "---|" * 9)
    prev = None
    spacings = [12.0, 10.0, 8.0, 7.0] if quick else [12.0, 10.0, 8.0, 7.0, 6.0, 5.0]
    for sp in spacings:
        kit = parse_kit({"units": "mm", "lx": sp, "ly": sp, "radii": [2.0]})
        c, cand, secs = run_fast(part, kit)
        n = c["configurations"]
        ratio = f"{c['fixtures'] / prev[1]:.2f}" if prev else "-"
        pred = f"{(sp / prev[0]) ** -5:.2f}" if prev else "-"
        print(
            f"| {sp:g} | {c['fixtures']} | {n} | {cand} | {cand / max(n, 1):.1f} | {secs:.2f} "
            f"| {n / secs:,.0f} | {ratio} | {pred} |",
            flush=True,
        )
        prev = (sp, c["fixtures"])


def _random_part(n: int, seed: int) -> Part:
    rng = np.random.default_rng(seed)
    ang = np.linspace(0, 2 * math.pi, n, endpoint=False) + rng.uniform(-0.3, 0.3, n) * (
        2 * math.pi / n
    )
    rad = rng.uniform(0.75, 1.0, n) * 20.0
    return build_part(f"random-{n}", "mm", np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))


def table_edges(quick: bool) -> None:
    kit = parse_kit({"units": "mm", "lx": 10.0, "ly": 10.0, "radii": [2.0]})
    print("\n## Random star-shaped parts (diameter about 40 mm), kit lx = ly = 10, r = 2\n")
    print(
        "| edges | fixtures | configs | candidates | cand/config | seconds | configs/s "
        "| microseconds per config |"
    )
    print("|" + "---|" * 8)
    for n in [6, 12, 24] if quick else [6, 12, 24, 36, 48]:
        part = _random_part(n, seed=n)
        c, cand, secs = run_fast(part, kit)
        m = c["configurations"]
        print(
            f"| {n} | {c['fixtures']} | {m} | {cand} | {cand / max(m, 1):.1f} | {secs:.2f} "
            f"| {m / secs:,.0f} | {1e6 * secs / max(m, 1):.0f} |",
            flush=True,
        )


ARC_KIT = {"units": "mm", "lx": 20.0, "ly": 20.0, "radii": [3.0]}  # --arc-spacing changes lx, ly
CHORD_TOL = 0.05  # mm: the DXF importer's default chord tolerance


def _as_chords(part: Part) -> Part:
    """The part with each arc as chords within CHORD_TOL, inaccessible (SPEC 1.1)."""
    from enumerator.arcs import densify

    loops, acc, first, offset = [], [], 0, 0
    for lp in part.loops:
        m = len(lp)
        bl = part.edge_bulge[first : first + m]
        pts, owner = densify(lp, np.roll(lp, -1, axis=0), bl, CHORD_TOL)
        acc += [
            offset + q for q, e in enumerate(owner) if bl[e] == 0 and part.accessible[first + e]
        ]
        loops.append(pts)
        first += m
        offset += len(pts)
    return build_part(part.name + " (chords)", part.units, loops[0], loops[1:], accessible=acc)


POLY_TOL = 1.0  # mm: the polygon twin (same outline, arcs as accessible chords within this)


def _as_polygon(part: Part) -> Part | None:
    """The same outline as a plain polygon of about the same size: each arc as a few
    accessible chords (POLY_TOL), every edge accessible as in the part; None when the
    chords do not make a valid polygon."""
    from enumerator.arcs import densify

    loops = []
    for lp, bl in _loops_with_bulges(part):
        pts, _ = densify(lp, np.roll(lp, -1, axis=0), bl, POLY_TOL)
        loops.append(pts)
    try:
        return build_part(part.name + " (polygon)", part.units, loops[0], loops[1:])
    except ValueError:
        return None


def _loops_with_bulges(part: Part) -> list[tuple[np.ndarray, np.ndarray]]:
    out, first = [], 0
    for lp in part.loops:
        out.append((lp, part.edge_bulge[first : first + len(lp)]))
        first += len(lp)
    return out


def _timed_fast(part: Part, kit: Kit) -> tuple[dict, int, float, float]:
    """counts, candidates, CPU seconds and wall seconds (fastest of REPEAT each)."""
    part = part.in_units(kit.units)
    collect(part, kit, enumerate_fast(part, kit))  # warm-up
    cpu = wall = math.inf
    for _ in range(REPEAT):
        stats = ItemStats()
        c0, w0 = time.process_time(), time.perf_counter()
        cc = collect(part, kit, enumerate_fast(part, kit, stats))
        cpu = min(cpu, time.process_time() - c0)
        wall = min(wall, time.perf_counter() - w0)
    return counts(cc), stats.candidates, cpu, wall


def table_arcs(ref_timeout: float, quick: bool) -> None:
    print("\n## Arc parts: exact arcs, arcs as inaccessible chords, and a polygon twin\n")
    print(f"kit: {json.dumps(ARC_KIT)}; polygon twin: arcs as accessible chords within "
          f"{POLY_TOL} mm. CPU and wall seconds are the fastest of {REPEAT} runs; the "
          "reference runs once (CPU seconds, in its own process).\n")  # fmt: skip
    print("| part | geometry | fixtures | configs | candidates | cand/config | fast CPU s "
          "| fast wall s | configs/CPU s | us/config | vs polygon twin | reference CPU s "
          "| reference / fast | same result |")  # fmt: skip
    print("|" + "---|" * 14)
    kit_d = dict(ARC_KIT)
    kit = parse_kit(kit_d)
    for pp in sorted((ROOT / "examples" / "arcs").glob("*.json")):
        exact = parse_part(_load(pp, "part"))
        twin = _as_polygon(exact)
        per_poly = None
        rows = [("exact arcs", exact), ("chords", _as_chords(exact))]
        if twin is not None:
            rows.append(("polygon twin", twin))
        results = []
        for label, part in rows:
            c, cand, cpu, wall = _timed_fast(part, kit)
            n = c["configurations"]
            per = 1e6 * cpu / n if n else math.nan
            if label == "polygon twin":
                per_poly = per
            results.append((label, part, c, cand, cpu, wall, n, per))
        for label, part, c, cand, cpu, wall, n, per in results:
            ref = None if quick else run_reference(part.to_dict(), kit_d, ref_timeout)
            rs, ratio, same = ("-", "-", "-") if ref is None else (
                f"{ref[1]:.1f}", f"{ref[1] / cpu:.1f}x", "yes" if ref[0] == c else "NO"
            )  # fmt: skip
            if ref is None and not quick:
                rs = f"> {ref_timeout:.0f}"
            vs = f"{per / per_poly:.1f}x" if per_poly and n else "-"
            print(f"| {exact.name} | {label} | {c['fixtures']} | {n} | {cand} "
                  f"| {cand / max(n, 1):.0f} | {cpu:.2f} | {wall:.2f} | {n / cpu:,.1f} "
                  f"| {per:,.0f} | {vs} | {rs} | {ratio} | {same} |", flush=True)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--ref-timeout", type=float, default=600.0)
    ap.add_argument("--quick", action="store_true", help="no reference runs, fewer rows")
    ap.add_argument("--tables", default="examples,spacing,edges")
    ap.add_argument("--only", help="example rows whose 'part+kit' contains one of these")
    ap.add_argument("--repeat", type=int, default=3, help="timed fast runs per input")
    ap.add_argument("--arc-spacing", type=float, default=20.0, help="hole spacing, arcs table")
    args = ap.parse_args()
    ARC_KIT["lx"] = ARC_KIT["ly"] = args.arc_spacing
    global REPEAT
    REPEAT = max(1, args.repeat)
    tables = args.tables.split(",")
    if "examples" in tables:
        table_examples(args.ref_timeout, args.quick, args.only)
    if "spacing" in tables:
        table_spacing(args.quick)
    if "edges" in tables:
        table_edges(args.quick)
    if "arcs" in tables:
        table_arcs(args.ref_timeout, args.quick)


if __name__ == "__main__":
    main()
