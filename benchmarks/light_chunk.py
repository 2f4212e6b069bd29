"""The lighting kernel in blocks of points against one call over all of them, interleaved.

Phong shading lights every covered pixel in one kernel call (``lighting.light``): about
110 elementwise NumPy passes, each over (k,) float32 temporaries. At a 512 x 512 frame's
~185 k pixels those temporaries (0.7 MB each) no longer fit the L2 cache; in blocks of
``chunk`` points they do. This times ``light`` on k points (random unit normals, float32,
column-major, as the Phong shader passes them) in the scene's lights and material, once
whole (``chunk`` None) and once in blocks of each size, call by call in turn after a
warm-up; per block size it prints the median of the per-call ratios blocked / whole, the
ratio of the minima, and the same two ratios of the process CPU time (less disturbed by
other processes on a shared machine). The load average is printed before and after.

With --frames LEVEL SIZE, whole Phong frames instead (``meshlight.render`` of an icosphere
of that level, the default scene at SIZE x SIZE) through renderers whose ``Tuning`` differ
only in ``light_chunk`` (2^30: one block), interleaved frame by frame; it prints the same
ratios of the frame's wall time and of its "shade" stage (interpolation and lighting), and
the median page faults of a frame (one block / blocked). --specular: benchmarks/objects.py's
two lights (directional and point) and a specular material.

Kernel cases: "directional" (the default scene: one directional light, infinite viewer, white
specular), "point" (a point light with attenuation and a local viewer: per-point light
vectors and half vectors).

Run: .venv/bin/python benchmarks/light_chunk.py [--points 185000] [--repeats 15]
[--chunks 8192 16384 32768 65536] [--cases directional point] [--frames LEVEL SIZE [--specular]]
"""

from __future__ import annotations

import argparse
import gc
import os
import resource
import statistics
import time

import numpy as np

from meshlight.assembly import prepare_mesh, render
from meshlight.camera import look_at
from meshlight.renderer.context import Renderer
from meshlight.renderer.lighting import light
from meshlight.renderer.lights import eye_space_lights
from meshlight.renderer.tuning import Tuning
from meshlight.scene import Scene

_SCENES = {
    "directional": {},
    "point": {
        "lights": [
            {
                "position": [1.0, 2.0, 3.0, 1.0],
                "attenuation": [1.0, 0.05, 0.01],
                "specular": [1.0, 1.0, 1.0],
            }
        ],
        "light_model": {"local_viewer": True},
    },
}


def _inputs(case: str, k: int):
    """(points, normals, lights, material, light model, reflection) of k points."""
    scene = Scene.from_dict(
        {**_SCENES[case], "material": {"specular": [0.5, 0.5, 0.5], "shininess": 32.0}}
    )
    cam = scene.camera
    lights = eye_space_lights(scene.lights, look_at(cam.eye, cam.target, cam.up))
    rng = np.random.default_rng(1)
    nrm = rng.normal(size=(3, k)).astype(np.float32)
    nrm /= np.sqrt((nrm * nrm).sum(axis=0))
    nrm[2] = np.abs(nrm[2])  # towards the eye, as visible pixels are
    pts = rng.uniform(-1.0, 1.0, size=(3, k)).astype(np.float32)
    pts[2] -= 4.0
    return pts.T, nrm.T, lights, scene.material, scene.light_model, scene.render.reflection


def _pairs(args, chunk: int, repeats: int):
    """(wall, cpu) ratios blocked / whole per call pair, and the minima of each side."""
    wall, cpu = [], []
    lo = {"wall": [np.inf, np.inf], "cpu": [np.inf, np.inf]}
    for _ in range(repeats):
        times = []
        for c in (None, chunk):
            gc.collect()
            w0, c0 = time.perf_counter(), time.process_time()
            light(*args, chunk=c)
            times.append((time.perf_counter() - w0, time.process_time() - c0))
        (w_whole, c_whole), (w_block, c_block) = times
        wall.append(w_block / w_whole)
        cpu.append(c_block / c_whole if c_whole > 0 else np.nan)
        lo["wall"] = [min(lo["wall"][0], w_whole), min(lo["wall"][1], w_block)]
        lo["cpu"] = [min(lo["cpu"][0], c_whole), min(lo["cpu"][1], c_block)]
    return wall, cpu, lo


_SPECULAR = {  # benchmarks/objects.py's lights, and a shiny material
    "lights": [{"position": [1.0, 1.0, 2.0, 0.0]}, {"position": [-1, 0.5, 2, 1]}],
    "material": {"specular": [0.5, 0.5, 0.5], "shininess": 16.0},
}


def _frame_pairs(level: int, size: int, chunk: int, repeats: int, specular: bool):
    """Per frame pair (whole, blocked): wall ratios, "shade" ratios, the minima (s), and
    the page faults (ru_minflt) of each side's frames."""
    scene = Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": level}},
            "image": {"width": size, "height": size},
            "render": {"shading": "phong"},
            **(_SPECULAR if specular else {}),
        }
    )
    mesh = prepare_mesh(scene)
    renderers = [Renderer(tuning=Tuning(light_chunk=c)) for c in (1 << 30, chunk)]
    images = [render(scene, mesh, renderer=rd).rgb for rd in renderers]  # warm-up
    if not np.array_equal(*images):
        raise SystemExit(f"frames: chunk {chunk} changed the image")
    wall, shade, faults = [], [], [[], []]
    lo = {"wall": [np.inf, np.inf], "shade": [np.inf, np.inf]}
    for _ in range(repeats):
        times = []
        for side, rd in enumerate(renderers):
            gc.collect()
            timings: dict[str, float] = {}
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            t0 = time.perf_counter()
            render(scene, mesh, timings=timings, renderer=rd)
            times.append((time.perf_counter() - t0, timings["shade"]))
            faults[side].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
        (w_whole, s_whole), (w_block, s_block) = times
        wall.append(w_block / w_whole)
        shade.append(s_block / s_whole)
        lo["wall"] = [min(lo["wall"][0], w_whole), min(lo["wall"][1], w_block)]
        lo["shade"] = [min(lo["shade"][0], s_whole), min(lo["shade"][1], s_block)]
    return wall, shade, lo, [statistics.median(f) for f in faults]


def _frames(level: int, size: int, chunks: list[int], repeats: int, specular: bool) -> None:
    lit = "two lights, specular" if specular else "the default light and material"
    print(f"Phong frames, level {level}, {size}^2, {lit}; {repeats} interleaved pairs")
    print(
        f"{'chunk':>7}{'frame ratio':>18}{'shade ratio':>18}{'shade ms':>10}{'ms':>8}"
        f"{'page faults':>16}"
    )
    for chunk in chunks:
        wall, shade, lo, faults = _frame_pairs(level, size, chunk, repeats, specular)
        print(
            f"{chunk:>7}"
            f"{statistics.median(wall):>10.3f} ({lo['wall'][1] / lo['wall'][0]:.3f})"
            f"{statistics.median(shade):>10.3f} ({lo['shade'][1] / lo['shade'][0]:.3f})"
            f"{lo['shade'][0] * 1e3:>10.2f}{lo['shade'][1] * 1e3:>8.2f}"
            f"{faults[0]:>8.0f}{faults[1]:>8.0f}",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=185_000)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--chunks", type=int, nargs="+", default=[8192, 16384, 32768, 65536])
    ap.add_argument("--cases", nargs="+", default=list(_SCENES), choices=list(_SCENES))
    ap.add_argument("--frames", type=int, nargs=2, metavar=("LEVEL", "SIZE"))
    ap.add_argument("--specular", action="store_true", help="frames: two lights, specular")
    args = ap.parse_args(argv)
    if args.frames:
        print(f"load {os.getloadavg()[0]:.1f}")
        _frames(*args.frames, args.chunks, args.repeats, args.specular)
        print(f"load {os.getloadavg()[0]:.1f}")
        return 0
    print(f"{args.points} points, {args.repeats} interleaved pairs; load {os.getloadavg()[0]:.1f}")
    print("ratio blocked / whole: median of the pairs (ratio of the minima); ms: minima")
    print(f"{'case':<13}{'chunk':>7}{'wall ratio':>18}{'CPU ratio':>18}{'whole ms':>10}{'ms':>8}")
    for case in args.cases:
        inputs = _inputs(case, args.points)
        reference = light(*inputs)
        for chunk in args.chunks:
            if not np.array_equal(light(*inputs, chunk=chunk), reference):
                raise SystemExit(f"{case}: chunk {chunk} changed the colours")
            wall, cpu, lo = _pairs(inputs, chunk, args.repeats)
            print(
                f"{case:<13}{chunk:>7}"
                f"{statistics.median(wall):>10.3f} ({lo['wall'][1] / lo['wall'][0]:.3f})"
                f"{statistics.median(cpu):>10.3f} ({lo['cpu'][1] / lo['cpu'][0]:.3f})"
                f"{lo['wall'][0] * 1e3:>10.2f}{lo['wall'][1] * 1e3:>8.2f}",
                flush=True,
            )
    print(f"load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
