"""meshlight's vertex normals against libigl and trimesh, timed in one run (issue 2).

Mesh: icosahedron level 8 (1,310,720 faces, 655,362 vertices) from meshlight.sphere.

Targets (ratio = meshlight time / peer time):
  from scratch, uniform and area:   vertex_normals(V, F, w) / igl.per_vertex_normals   <= 2.5
  from scratch, against trimesh:    trimesh.Trimesh(V, F, process=False).vertex_normals
                                    / vertex_normals(V, F, "area")                      >= 3
  recompute after the vertices move, uniform and area:
                                    VertexNormalOperator.normals(V', w) / igl           < 1

Every pair is timed interleaved (meshlight, peer, meshlight, peer, ...) after a warm-up, so
both see the same machine load; the median and the minimum of --repeats runs are printed
(on a shared machine the minimum is the steadier estimate; the targets use the median).
Each recompute run moves the vertices first (untimed), so nothing can be cached.

Run: .venv/bin/python benchmarks/normals.py [--repeats 9] [--level 8] [--strict]
(--strict: exit status 1 if a target is missed).
"""

from __future__ import annotations

import argparse
import statistics
import time

import igl
import numpy as np
import trimesh

from meshlight.geometry.normals import VertexNormalOperator, vertex_normals
from meshlight.geometry.sphere import sphere

IGL = {
    "uniform": igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_UNIFORM,
    "area": igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_AREA,
    "angle": igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE,
}


def interleaved(ours, peer, repeats: int, prepare=None) -> tuple[list[float], list[float]]:
    """Times (seconds) of ``ours()`` and ``peer()``, alternating, after one warm-up each;
    ``prepare()`` (untimed) runs before every timed call."""
    prepare = prepare or (lambda: None)
    prepare()
    ours()
    peer()
    times = ([], [])
    for _ in range(repeats):
        for fn, out in ((ours, times[0]), (peer, times[1])):
            prepare()
            start = time.perf_counter()
            fn()
            out.append(time.perf_counter() - start)
    return times


def row(label: str, ours: list[float], peer: list[float], target: str, ok: bool) -> str:
    med = statistics.median(ours) / statistics.median(peer)
    low = min(ours) / min(peer)
    return (
        f"{label:<34} {statistics.median(ours) * 1e3:>9.1f} {statistics.median(peer) * 1e3:>9.1f}"
        f" {med:>8.2f} {low:>8.2f}  {target:<8} {'ok' if ok else 'MISSED'}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--level", type=int, default=8)
    parser.add_argument("--strict", action="store_true")
    args = parser.parse_args()

    mesh = sphere("icosahedron", level=args.level)
    V, F = mesh.vertices, mesh.faces
    print(f"{mesh.name}: {mesh.n_vertices:,} vertices, {mesh.n_faces:,} faces")
    print(
        f"{'case':<34} {'ours ms':>9} {'peer ms':>9} {'ratio':>8} {'min/min':>8}  "
        f"{'target':<8} result"
    )
    missed = 0
    for w in ("uniform", "area", "angle"):
        ours, peer = interleaved(
            lambda w=w: vertex_normals(V, F, w),
            lambda w=w: igl.per_vertex_normals(V, F, IGL[w]),
            args.repeats,
        )
        ratio = statistics.median(ours) / statistics.median(peer)
        targeted = w != "angle"
        ok = ratio <= 2.5 or not targeted
        missed += not ok
        print(row(f"scratch {w} / igl", ours, peer, "<= 2.5" if targeted else "-", ok))

    ours, peer = interleaved(
        lambda: vertex_normals(V, F, "area"),
        lambda: trimesh.Trimesh(V, F, process=False).vertex_normals,
        max(3, args.repeats // 3),
    )
    ratio = statistics.median(peer) / statistics.median(ours)
    ok = ratio >= 3
    missed += not ok
    print(
        row("scratch area / trimesh", ours, peer, ">= 3x", ok) + f"  (trimesh {ratio:.1f}x slower)"
    )

    operator = VertexNormalOperator(F, len(V))
    rng = np.random.default_rng(0)
    moved = [V]

    def move():
        moved[0] = V * rng.uniform(0.9, 1.1, (len(V), 1))

    for w in ("uniform", "area", "angle", "max"):
        peer_w = IGL.get(w, IGL["area"])
        ours, peer = interleaved(
            lambda w=w: operator.normals(moved[0], w),
            lambda p=peer_w: igl.per_vertex_normals(moved[0], F, p),
            args.repeats,
            prepare=move,
        )
        ratio = statistics.median(ours) / statistics.median(peer)
        targeted = w in ("uniform", "area")
        ok = ratio < 1 or not targeted
        missed += not ok
        peer_name = "igl" if w in IGL else "igl area"
        label = f"recompute {w} / {peer_name}"
        print(row(label, ours, peer, "< 1" if targeted else "-", ok))
    if missed:
        print(f"{missed} target(s) missed")
    return 1 if (missed and args.strict) else 0


if __name__ == "__main__":
    raise SystemExit(main())
