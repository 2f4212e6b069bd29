"""Ray-traced frames: meshlight's Whitted ray tracer against Mitsuba 3 and against its own
rasterizer, in one run.

Targets (issue 12), icosphere level 5 (20 k faces) on a 6 x 6 floor (2 objects), 512 x 512:

- "vs Mitsuba": one point light with shadows, 1 sample per pixel, direct light only.
  Mitsuba 3 ``scalar_rgb`` renders the scene (built once, ``mi.load_dict``) with its stock
  ``direct`` integrator at one emitter sample and no BSDF sample per hit (one shadow ray
  per hit, as meshlight casts) and its default threads (all cores), as its users call
  ``mi.render``; meshlight's frame is the whole ``render_raytrace`` call on a prepared
  ``World``: the lights moved into eye space, camera rays, primary rays, shadow rays,
  lighting, composition. Neither side's scene load is timed: Mitsuba's ``load_dict`` (its
  BVH) is made once before timing, and so are the world's BVH and per-face tables
  (``World.ray_scene``, made on the warm-up frame and kept with the world). Target:
  meshlight's time <= 1.5 x Mitsuba's.
- "mirror bounce": one directional light with shadows and a floor of reflectivity 0.3
  (``render.max_depth = 1``), against the rasterizer's frame of the same scene
  (``render_mesh`` on the merged mesh) unshadowed and shadow-mapped (``render.shadows =
  "map"``, a 2048 x 2048 map rendered in each frame). Target: <= 8 x the shadow-mapped
  frame.

Calls are interleaved (peer, meshlight, peer, ...) after a warm-up; medians and minima of
--repeats calls are printed, with the median of the per-pair ratios (meshlight call i /
peer call i) and the ratio of the minima, and the median CPU time of each (all threads:
``time.process_time``). The machine may be shared: the pairs, the minima and the CPU
times are the steadier figures then. The ray tracer's stages (set-up, nearest-hit
queries, shading with its shadow rays) follow each ray-traced row.

Run: .venv/bin/python benchmarks/raytrace.py [--repeats 7] [--size 512] [--strict]
(--strict: exit status 1 if a target is missed).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer import mitsuba_replay
from meshlight.renderer.pipeline import render_mesh
from meshlight.renderer.raytrace import render_raytrace
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Material, Scene

MITSUBA_TARGET = 1.5
MAPPED_TARGET = 8.0


def _objects() -> tuple[Mesh, Mesh]:
    m = sphere("icosahedron", level=5)
    ball = Mesh(m.vertices, m.faces, m.vertices.copy(), name="ball")
    V = np.array([[-3.0, -1.0, -3.0], [-3.0, -1.0, 3.0], [3.0, -1.0, 3.0], [3.0, -1.0, -3.0]])
    floor = Mesh(
        V, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0.0, 1.0, 0.0], (4, 1)), name="floor"
    )
    return ball, floor


def _scene(size: int, light: dict, **render) -> Scene:
    return Scene.from_dict(
        {
            "image": {"width": size, "height": size},
            "render": {"shading": "phong", "method": "raytrace", "max_depth": 0, **render},
            "camera": {"eye": [0.0, 2.0, 5.0], "target": [0.0, -0.3, 0.0], "fovy": 45.0},
            "light_model": {"ambient": [0.0, 0.0, 0.0]},
            "material": {"ambient": [0.0, 0.0, 0.0], "diffuse": [0.7, 0.7, 0.7]},
            "lights": [light],
        }
    )


@dataclass(frozen=True)
class Timed:
    """One fn's calls: wall seconds of each call in turn (``wall``), median CPU seconds of
    all threads (``cpu``)."""

    wall: list[float]
    cpu: float

    @property
    def median(self) -> float:
        return statistics.median(self.wall)

    @property
    def min(self) -> float:
        return min(self.wall)


def _interleaved(fns: list, repeats: int) -> list[Timed]:
    """Each fn's ``Timed`` calls, called in turn ``repeats`` times after a warm-up (call i
    of one fn ran just before or after call i of the others)."""
    for fn in fns:
        fn()
    times = [[] for _ in fns]
    cpu = [[] for _ in fns]
    for _ in range(repeats):
        for fn, ts, cs in zip(fns, times, cpu, strict=True):
            c0, t0 = time.process_time(), time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
            cs.append(time.process_time() - c0)
    return [Timed(ts, statistics.median(cs)) for ts, cs in zip(times, cpu, strict=True)]


def _row(label: str, peer: str, a: Timed, b: Timed) -> float:
    """Print one comparison (peer a, meshlight b); returns the median of the per-pair
    ratios (meshlight call i / peer call i: each pair ran side by side, so a busy spell of
    the machine slows both), printed with the ratio of the minima."""
    ratio = statistics.median(m / p for p, m in zip(a.wall, b.wall, strict=True))
    print(
        f"{label:<16}{peer:<22}{a.median * 1e3:>8.1f} /{a.min * 1e3:>7.1f} ms"
        f"  {b.median * 1e3:>8.1f} /{b.min * 1e3:>7.1f} ms"
        f"  {ratio:>6.2f} /{b.min / a.min:>5.2f}"
        f"  {a.cpu * 1e3:>7.1f} /{b.cpu * 1e3:>7.1f} ms {b.cpu / a.cpu:>5.2f}"
    )
    return ratio


def _stages(frame, repeats: int = 5) -> None:
    """Print the ray tracer's stages (``Image.timings``: they cover the whole call) as
    medians of ``repeats`` frames, beside the median frame."""
    stages, walls = {}, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        image = frame()
        walls.append(time.perf_counter() - t0)
        for k, v in image.timings.items():
            stages.setdefault(k, []).append(v)
    medians = {k: statistics.median(v) for k, v in stages.items()}
    print(
        f"{'':<16}(ray tracer stages, medians of {repeats} frames: "
        + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in medians.items())
        + f"; sum {sum(medians.values()) * 1e3:.0f} ms of a {statistics.median(walls) * 1e3:.0f}"
        " ms frame)"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--strict", action="store_true", help="exit 1 if a target is missed")
    args = ap.parse_args(argv)
    ball, floor = _objects()
    n = args.size
    print(f"ray-traced frames, {ball.n_faces + floor.n_faces} faces, {n} x {n}, 1 sample/pixel")
    print(
        f"{'frame':<16}{'peer':<22}{'peer med/min':>20}  {'meshlight med/min':>20}"
        f"  {'ratio pairs/min':>14}  {'CPU peer/ml, ratio':>24}"
    )
    missed = []

    point = _scene(n, {"position": [2.0, 4.0, 3.0, 1.0], "attenuation": [0, 0, 1],
                       "diffuse": [20.0, 20.0, 20.0], "specular": [0, 0, 0]})  # fmt: skip
    world = World.of([ball, floor])
    ok, why = mitsuba_replay.mitsuba_available()
    if ok:
        mi = mitsuba_replay._import_mitsuba()
        objects = mitsuba_replay._objects(point, [ball, floor])
        d = mitsuba_replay.scene_dict(mi, point, objects)
        d["integrator"] = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0}
        built = mi.load_dict(d)
        theirs = np.array(mi.render(built, seed=0))[..., :3]
        ours = render_raytrace(point, world).rgb
        agree = float((np.abs(ours - theirs).max(-1) <= 2 / 255).mean())
        a, b = _interleaved(
            [lambda: mi.render(built, seed=0), lambda: render_raytrace(point, world)],
            args.repeats,
        )
        ratio = _row("vs Mitsuba", "Mitsuba direct 1 spp", a, b)
        print(f"{'':<16}(images agree within 2/255 on {agree:.1%} of the pixels)")
        _stages(lambda: render_raytrace(point, world))
        if ratio > MITSUBA_TARGET:
            missed.append(f"vs Mitsuba: {ratio:.2f} x (median) > {MITSUBA_TARGET}")
    else:
        print(f"vs Mitsuba: skipped ({why})")

    sun = _scene(n, {"position": [1.0, 2.0, 1.5, 0.0], "specular": [0, 0, 0]}, max_depth=1)
    shiny = Material(ambient=(0, 0, 0, 1), diffuse=(0.7, 0.7, 0.7, 1), reflectivity=0.3)
    mirror_world = World((WorldObject(ball), WorldObject(floor, material=shiny)))
    raster = sun.with_overrides({"render.method": "raster"})
    mapped = raster.with_overrides({"render.shadows": "map", "shadow_map.size": 2048})
    merged = mirror_world.merged.mesh
    plain_t, mapped_t, traced_t = _interleaved(
        [
            lambda: render_mesh(raster, merged),
            lambda: render_mesh(mapped, merged),
            lambda: render_raytrace(sun, mirror_world),
        ],
        args.repeats,
    )
    _row("mirror bounce", "raster, unshadowed", plain_t, traced_t)
    ratio = _row("mirror bounce", "raster, 2048 map", mapped_t, traced_t)
    _stages(lambda: render_raytrace(sun, mirror_world))
    if ratio > MAPPED_TARGET:
        missed.append(f"mirror bounce: {ratio:.2f} x the shadow-mapped frame > {MAPPED_TARGET}")
    print(
        f"targets: vs Mitsuba <= {MITSUBA_TARGET} x; shadows + mirror bounce <= "
        f"{MAPPED_TARGET} x the shadow-mapped frame"
    )
    for m in missed:
        print("MISSED", m)
    return 1 if (missed and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main())
