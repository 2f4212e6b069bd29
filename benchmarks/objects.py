"""N objects against one mesh of the same faces, timed in one run.

Target (issue 11): rendering a world of N objects costs no more than rendering one mesh with
the same total faces plus 5 %. The world: N spheres (level 3, 1280 faces each) on a grid,
each placed by its own glTranslate / glScale and in its own material (so the pixels are lit
a material at a time); the one mesh: the same world merged (``World.merged.mesh``, the same
vertices and faces) rendered by ``render_mesh`` in one material, the first object's (the
same lighting terms: with a specular term, as every object has). Both through
``meshlight.render``'s renderer at --size, for each shading mode, interleaved (world, mesh,
world, ...) after a warm-up; the median and the minimum of --repeats runs are printed, and
two ratios world / mesh: the median of the per-pair ratios (each world run over the mesh run
beside it) and the ratio of the minima; the target holds when both do. Building the world
(meshes, normals) is outside the timing, as preparing the mesh is for the one mesh. The load
average is printed before and after (2 cores shared: a loaded run is noisier).

Run: .venv/bin/python benchmarks/objects.py [--objects 16] [--size 512] [--repeats 9]
[--shading flat gouraud phong] [--clock wall|cpu] [--stages] [--strict] (--strict: exit status
1 if the target is missed; --clock cpu: the process's CPU time, all threads, instead of the wall
clock: less disturbed by other processes on a shared machine, though not by their use of the
caches; --stages: also the median wall time of each stage of the renders, ``Image.timings``,
world and mesh, and their difference: where the world's extra time goes).
"""

from __future__ import annotations

import argparse
import functools
import os
import statistics
import sys
import time

from meshlight.assembly import build_world
from meshlight.renderer.pipeline import render_mesh, render_world
from meshlight.scene import Scene

TARGET = 1.05  # world / one mesh


def world_scene(n: int, size: int, shading: str) -> Scene:
    """N small spheres on a grid filling the default view, each its own colour."""
    cols = max(1, round(n**0.5))
    rows = -(-n // cols)
    step = 2.4 / max(cols, rows)
    objects = []
    for i in range(n):
        r, c = divmod(i, cols)
        objects.append(
            {
                "mesh": {"sphere": {"level": 3}},
                "translate": [(c - (cols - 1) / 2) * step, ((rows - 1) / 2 - r) * step, 0.0],
                "scale": 0.45 * step,
                "material": {
                    "diffuse": [0.2 + 0.6 * (i % 3) / 2, 0.3 + 0.5 * (i % 5) / 4, 0.8],
                    "specular": [0.5, 0.5, 0.5],
                    "shininess": 16.0 + i,
                },
            }
        )
    return Scene.from_dict(
        {
            "image": {"width": size, "height": size},
            "render": {"shading": shading},
            "lights": [{"position": [1.0, 1.0, 2.0, 0.0]}, {"position": [-1, 0.5, 2, 1]}],
            "objects": objects,
        }
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=16)
    parser.add_argument("--size", type=int, default=512)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--shading", nargs="+", default=["flat", "gouraud", "phong"])
    parser.add_argument(
        "--clock", choices=("wall", "cpu"), default="wall", help="cpu: this process's CPU time"
    )
    parser.add_argument("--stages", action="store_true", help="median time of each stage")
    parser.add_argument("--strict", action="store_true")
    args = parser.parse_args(argv)
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    missed = False
    print(f"{args.objects} spheres of 1280 faces at {args.size} x {args.size}")
    print(f"load average {os.getloadavg()[0]:.2f}")
    head = ("shading", "world ms (med/min)", "mesh ms (med/min)", "ratio pairs/min")
    print(f"{head[0]:<8} {head[1]:>20} {head[2]:>20} {head[3]:>15}")
    for shading in args.shading:
        scene = world_scene(args.objects, args.size, shading)
        world = build_world(scene)
        merged = world.merged.mesh
        # in the first object's material: the same lighting terms (a specular one too)
        one = scene.replace(objects=(), material=world.objects[0].material)
        runs = {
            "world": functools.partial(render_world, scene, world),
            "mesh": functools.partial(render_mesh, one, merged),
        }
        for run in runs.values():  # warm-up
            run()
        times = {name: [] for name in runs}
        stages = {name: {} for name in runs}  # name -> stage -> seconds per run
        for _ in range(args.repeats):
            for name, run in runs.items():
                t0 = clock()
                timings = run().timings  # (the image dropped at once: its memory is reused)
                times[name].append(clock() - t0)
                for stage, seconds in timings.items():
                    stages[name].setdefault(stage, []).append(seconds)
        med = {k: statistics.median(v) for k, v in times.items()}
        low = {k: min(v) for k, v in times.items()}
        # each world run against the mesh run beside it (a busy machine slows both alike)
        pairs = [w / m for w, m in zip(times["world"], times["mesh"], strict=True)]
        ratio_med, ratio_min = statistics.median(pairs), low["world"] / low["mesh"]
        print(
            f"{shading:<8} {1e3 * med['world']:>10.1f}/{1e3 * low['world']:<9.1f}"
            f" {1e3 * med['mesh']:>10.1f}/{1e3 * low['mesh']:<9.1f}"
            f" {ratio_med:>7.3f}/{ratio_min:<7.3f}"
        )
        missed |= max(ratio_med, ratio_min) > TARGET
        if args.stages:
            for stage, seconds in stages["world"].items():
                w = statistics.median(seconds)
                m = statistics.median(stages["mesh"].get(stage, [0.0]))
                print(
                    f"  {stage:<10} world {1e3 * w:7.2f} mesh {1e3 * m:7.2f}"
                    f" world - mesh {1e3 * (w - m):+6.2f} ms (wall, medians)"
                )
    print(f"load average {os.getloadavg()[0]:.2f}")
    print(f"target: world / mesh <= {TARGET} (both ratios){' MISSED' if missed else ''}")
    return 1 if missed and args.strict else 0


if __name__ == "__main__":
    sys.exit(main())
