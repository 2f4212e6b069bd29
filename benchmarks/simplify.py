"""Time meshlight.simplify against the raw backend calls, and refine_silhouette.

    .venv/bin/python benchmarks/simplify.py [--repeats 7] [--ratio 0.05] [--methods fast] [--strict]

For each backend, on the Stanford bunny (56k faces, ``meshlight sample bunny``) and an
icosphere of level 6 (82k faces): ``meshlight.simplify`` (clean-up, the input checks, the
backend, compaction, Euler / boundary bookkeeping, normals) against the backend called as
its users call it on the same arrays (fast-simplification's ``simplify``; pymeshlab's
MeshSet with the same filter and options; libigl's ``qslim``), interleaved call by call
after one warm-up of each: the median of the per-pair ratios meshlight / raw and the ratio
of the minima, of wall and of CPU time (the CPU time survives a loaded machine better).
Target (issue 15): at most 1.2 for every backend (``--strict`` exits 1 when a median of
the wall ratios misses it; ``--methods fast`` times one backend). Then
``refine_silhouette`` of the simplified bunny against the original and of an icosahedron
level 1 against its sphere, with the time of one rasterization of the result for scale.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

TARGET = 1.2


def _median(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _interleaved(ours, raw, repeats: int) -> dict[str, tuple[list[float], list[float]]]:
    """Per-call wall and CPU times of ours() and raw(), alternating (which goes first
    alternates too), after one warm-up of each: both see the same machine load. Returns
    {"wall": (ours, raw), "cpu": (ours, raw)} in seconds."""
    ours(), raw()
    times: dict[str, tuple[list[float], list[float]]] = {"wall": ([], []), "cpu": ([], [])}
    for i in range(repeats):
        for fn, k in ((ours, 0), (raw, 1))[:: 1 if i % 2 else -1]:
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            times["cpu"][k].append(time.process_time() - c0)
            times["wall"][k].append(time.perf_counter() - t0)
    return times


def _ratios(t_ours: list[float], t_raw: list[float]) -> tuple[float, float]:
    """(median of the per-pair ratios, ratio of the minima) ours / raw."""
    pairs = [a / b for a, b in zip(t_ours, t_raw, strict=True)]
    return statistics.median(pairs), min(t_ours) / min(t_raw)


def _raw_calls(V, F, target):
    import fast_simplification
    import igl
    import pymeshlab

    def meshlab():
        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(V, F.astype(np.int32)))
        ms.meshing_decimation_quadric_edge_collapse(
            targetfacenum=target,
            preservenormal=True,
            preservetopology=True,
            optimalplacement=True,
            autoclean=True,
        )
        out = ms.current_mesh()
        return out.vertex_matrix(), out.face_matrix()

    return {
        "fast": lambda: fast_simplification.simplify(V, F, target_count=target),
        "meshlab": meshlab,
        "igl": lambda: igl.qslim(V, F.astype(np.int32), target),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--ratio", type=float, default=0.05)
    p.add_argument("--strict", action="store_true", help="exit 1 if a median misses 1.2")
    p.add_argument("--methods", default="fast,meshlab,igl", help="backends to time")
    args = p.parse_args()
    methods = args.methods.split(",")

    from meshlight.analysis.simplify_rows import framing_scene
    from meshlight.camera import CameraMatrices
    from meshlight.data import sample_path
    from meshlight.geometry.silhouette import refine_silhouette
    from meshlight.geometry.simplify import simplify
    from meshlight.geometry.sphere import sphere
    from meshlight.io import load_mesh
    from meshlight.renderer.raster import rasterize

    bunny = load_mesh(sample_path("bunny"))
    meshes = {"bunny": bunny, "icosphere L6": sphere("icosahedron", level=6)}
    print(f"simplify to {args.ratio:g} of the faces; meshlight / raw call, {args.repeats} pairs")
    print(f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(
        f"{'mesh':14s} {'method':8s} {'meshlight med/min (s)':>22s} {'raw med/min (s)':>17s}"
        f" {'wall ratio':>16s} {'CPU ratio':>16s}"
    )
    missed = []
    for label, mesh in meshes.items():
        V, F = mesh.vertices, mesh.faces
        target = int(round(args.ratio * len(F)))
        for method, raw in _raw_calls(V, F, target).items():
            if method not in methods:
                continue
            times = _interleaved(
                lambda m=method, g=mesh, n=target: simplify(g, faces=n, method=m), raw, args.repeats
            )
            t_ours, t_raw = times["wall"]
            med, low = _ratios(t_ours, t_raw)
            cpu_med, cpu_low = _ratios(*times["cpu"])
            print(
                f"{label:14s} {method:8s} {statistics.median(t_ours):11.3f} /{min(t_ours):7.3f}"
                f"   {statistics.median(t_raw):8.3f} /{min(t_raw):7.3f}"
                f"   {med:6.2f} /{low:5.2f}    {cpu_med:6.2f} /{cpu_low:5.2f}"
            )
            if med > TARGET:
                missed.append(f"{label} {method}: median ratio {med:.2f} > {TARGET}")
    print(f"target: meshlight / raw <= {TARGET} for every backend (medians of the pairs)")
    print("ratios: median of the per-pair ratios / ratio of the minima, wall and CPU time")
    for line in missed:
        print("missed:", line)

    scene = framing_scene(bunny)
    cam = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
    coarse = simplify(bunny, ratio=args.ratio).mesh
    ball = sphere("icosahedron", level=1)
    ball_scene = framing_scene(ball)
    cam0 = CameraMatrices.from_camera(
        ball_scene.camera, ball_scene.image.width, ball_scene.image.height
    )
    cases = [
        (
            "bunny 5% onto original, 0.5 px",
            cam,
            lambda: refine_silhouette(coarse, cam, max_error_px=0.5, surface=bunny),
        ),
        (
            "icosahedron L1 onto sphere, 0.5 px",
            cam0,
            lambda: refine_silhouette(ball, cam0, max_error_px=0.5),
        ),
    ]
    print(f"{'refine_silhouette':36s} {'refine (s)':>10s} {'raster (s)':>10s} {'ratio':>7s}")
    for name, c, fn in cases:
        mesh = fn()
        clip = c.eye_to_clip(c.to_eye(mesh.vertices))
        t_ref = _median(fn, args.repeats)
        t_ras = _median(
            lambda c=c, clip=clip, faces=mesh.faces: rasterize(clip, faces, c.width, c.height),
            args.repeats,
        )
        print(f"{name:36s} {t_ref:10.4f} {t_ras:10.4f} {t_ref / t_ras:7.2f}")
    return 1 if args.strict and missed else 0


if __name__ == "__main__":
    sys.exit(main())
