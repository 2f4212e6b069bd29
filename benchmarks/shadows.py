"""Shadow-mapped frames against the same frames unshadowed, and shadow rays, in one run.

Target (issue 12): a 512 x 512 shadow-mapped frame (one directional light, 2048 x 2048
map, icosphere level 5 on a floor) at most 2x the same frame unshadowed (ratio = shadowed
time / unshadowed time <= 2).

Frames: Phong shading, the sphere (radius 0.5, 20 k faces) resting 0.2 above a 4 x 4 floor
(two triangles), one directional light from above; every frame is a whole
``render_mesh`` call (the map is rendered in each shadowed frame, as a moving light or
object needs). Rows: unshadowed, the map at 2048 (the target), 1024 and 512, and shadow rays
("ray": Embree from every visible sample). Calls are interleaved (none, map, ..., none,
map, ...) after --warmup rounds (the first rounds of a process page-fault 1-2 k pages a
frame, 5-7 ms of each frame of either kind, until glibc's mmap threshold has risen to the
frames' arrays: about 7 rounds); medians and minima of --repeats calls, and the ratios to the
unshadowed frame: the median of the per-round ratios and the ratio of the minima. The
"shadow" column is the shadow set-up stage alone (the light matrices, or the ray scene): the
map itself is rendered on demand at the texels the camera's samples look up, so its cost and
the per-sample test fall in the shading stage. The machine may be shared: the minimum is the
steadier figure then, and so is the process's CPU time ("cpu ratio": the same ratios of
``time.process_time``; Embree's threads add theirs to the "ray" row's).

--stages: where a map 2048 frame's time goes instead: timers around the shadow path's
functions (``stage_table``), each stage's median and minimum time per frame, summed over
the threads it ran in (with threads, the light-view scan runs in a helper while the camera
rasterizes, and the stages under "map depth at the texels" in both threads at once: their
sum exceeds the frame's share of them).

--skip: what leaving the pixels that face away from the light out of the lookups
(``ShadingInputs.lit_pixel_visibility``) gains, for lights at several heights: the share of
pixels facing away, and the CPU time of map 2048 frames that leave them out however few
they are against frames that never do (interleaved; median of the per-pair ratios and the
ratio of the minima): the evidence for ``MIN_SKIPPED``.

--threads N: every frame by a renderer of ``Tuning(threads=N)`` (default: the default
tuning, min(4, cores)); --threads 1 shows the frames without the shadows' helper threads
(``Tuning.threaded_map_texels``, ``threaded_lookups``). --one-thread-row: one more row in
the same rounds, the map 2048 frame by a one-thread renderer (what the threads gain).

Run: .venv/bin/python benchmarks/shadows.py [--repeats 7] [--warmup 8] [--strict] [--stages]
[--target-only] [--skip] [--threads N] [--one-thread-row] (--strict: exit status 1 if the
target is missed; --target-only: the unshadowed and map 2048 rows only).
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys
import threading
import time

import numpy as np

from meshlight.geometry.normals import vertex_normals
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer.context import Renderer
from meshlight.renderer.pipeline import render_mesh
from meshlight.renderer.tuning import Tuning
from meshlight.renderer.world import World, WorldObject
from meshlight.scene import Scene

TARGET = 2.0


def sphere_on_floor(level: int = 5) -> Mesh:
    ball = sphere(level=level, radius=0.5)
    ball = ball.with_normals(vertex_normals(ball.vertices, ball.faces))
    lift = np.eye(4)
    lift[1, 3] = 0.7
    V = np.array([[-2.0, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]])
    floor = Mesh(V, np.array([[0, 2, 1], [0, 3, 2]]), np.tile([0.0, 1.0, 0.0], (4, 1)))
    return World((WorldObject(ball, lift), WorldObject(floor))).merged.mesh


def scene(shadows: str, size: int = 2048, light=(0.3, 1.0, 0.2, 0.0)) -> Scene:
    return Scene.from_dict(
        {
            "image": {"width": 512, "height": 512},
            "camera": {"eye": [0.0, 2.5, 4.0], "target": [0.0, 0.3, 0.0], "fovy": 40.0},
            "render": {"shading": "phong", "shadows": shadows},
            "lights": [{"position": list(light), "ambient": [0.1] * 3}],
            "shadow_map": {"size": size},
        }
    )


def stage_table():
    """The stages --stages times: [(label, owner, attribute, within)]: the function
    ``owner.attribute`` (a module's global, as its callers there look it up, or a class's
    method), timed only inside calls of the stage labelled ``within`` (None: all calls)."""
    from meshlight.renderer import raster, shadowmap, shadows
    from meshlight.renderer.pixelsets import PixelSet
    from meshlight.renderer.shaders import inputs

    depth, inside = "map depth at the texels", "texels resolved (bands)"
    return [
        ("eye points of the samples", inputs, "at_pixels", None),
        ("shadow-map visibility", shadows, "visibility", None),
        ("light window (transform)", shadowmap, "_light_window", None),
        ("texels under the points", shadowmap, "_texels", None),
        (depth, shadowmap.DepthMap, "stored_at", None),
        ("set of texels, lookups' ranks", PixelSet, "ranked", depth),
        ("light-view scan", shadowmap, "scan", None),
        (inside, shadowmap, "fragments_in", None),
        ("candidates at the texels", raster, "_candidates_at", None),
        ("nearest triangle (GL_LESS)", raster, "_nearest_at", None),
        ("winners' planes", raster, "_fragments", inside),
        ("offset, quantised depth", shadowmap.DepthMap, "_quantised", None),
        ("texel ranks of the spans", PixelSet, "rank", inside),  # (in the bands' threads)
    ]


def stages(mesh: Mesh, frames: int, rd: Renderer, warmup: int = 1) -> None:
    """Print the time per frame of each of ``stage_table``'s stages and of the whole frame
    (median and minimum of ``frames`` map 2048 frames by ``rd``), by timers around the
    functions (a stage run in a helper thread is timed there, alongside the others)."""
    table = stage_table()
    spent = {label: [0.0] for label, *_ in table}
    active = collections.Counter()  # how deep each thread is inside each stage's calls

    def timed(label, fn, within):
        def run(*args, **kwargs):
            t0, me = time.perf_counter(), threading.get_ident()
            active[label, me] += 1
            try:
                return fn(*args, **kwargs)
            finally:
                active[label, me] -= 1
                if within is None or active[within, me]:
                    spent[label][-1] += time.perf_counter() - t0

        return run

    undo = []
    for label, owner, name, within in table:
        raw = owner.__dict__[name]
        if isinstance(raw, classmethod):
            wrapped = classmethod(timed(label, raw.__func__, within))
        else:
            wrapped = timed(label, raw, within)
        undo.append((owner, name, raw))
        setattr(owner, name, wrapped)
    frame = []
    try:
        sc = scene("map", 2048)
        for _ in range(warmup):
            render_mesh(sc, mesh, renderer=rd)
        for _ in range(frames):
            for v in spent.values():
                v.append(0.0)
            t0 = time.perf_counter()
            render_mesh(sc, mesh, renderer=rd)
            frame.append(time.perf_counter() - t0)
    finally:
        for owner, name, raw in reversed(undo):
            setattr(owner, name, raw)
    print(f"map 2048 frame by stage ({frames} frames), ms per frame, median / min:")
    for label, ts in [("the whole frame", frame)] + [(k, v[1:]) for k, v in spent.items()]:
        print(f"{label:<32}{statistics.median(ts) * 1e3:>8.2f} /{min(ts) * 1e3:>6.2f}")


def skip_study(mesh: Mesh, frames: int, rd: Renderer) -> None:
    """Print, for directional lights at several heights, the share of pixels facing away and
    the CPU ratio of map 2048 frames leaving them out of the lookups (``MIN_SKIPPED`` 0) to
    frames looking every pixel up (``MIN_SKIPPED`` above 1), interleaved."""
    from meshlight.renderer.shaders import inputs

    saved, facing_away = inputs.MIN_SKIPPED, inputs.facing_away
    shares = []

    def counted(normals, lights):
        away = facing_away(normals, lights)
        shares.append(float(away.mean()))
        return away

    print(f"map 2048 frames, skipping pixels facing away / not ({frames} pairs), CPU time:")
    print(f"{'light (x, y, z, 0)':<26}{'facing away':>12}{'ratio med/min':>16}")
    inputs.facing_away = counted
    try:
        for height in (1.0, 0.15, -0.3):
            light = (0.3, height, 0.2, 0.0)
            sc = scene("map", 2048, light)
            cpu = {0.0: [], 2.0: []}
            for share in cpu:  # warm-up
                inputs.MIN_SKIPPED = share
                render_mesh(sc, mesh, renderer=rd)
            for _ in range(frames):
                for share, ts in cpu.items():
                    inputs.MIN_SKIPPED = share
                    c0 = time.process_time()
                    render_mesh(sc, mesh, renderer=rd)
                    ts.append(time.process_time() - c0)
            pair = statistics.median(a / b for a, b in zip(cpu[0.0], cpu[2.0], strict=True))
            low = min(cpu[0.0]) / min(cpu[2.0])
            print(f"{str(light):<26}{shares[-1]:>12.3f}{pair:>10.3f} /{low:>6.3f}")
    finally:
        inputs.MIN_SKIPPED, inputs.facing_away = saved, facing_away


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=8, help="rounds before the timed ones")
    ap.add_argument("--strict", action="store_true", help="exit 1 if the target is missed")
    ap.add_argument("--stages", action="store_true", help="time the map frame's stages")
    ap.add_argument("--target-only", action="store_true", help="only none and map 2048")
    ap.add_argument("--skip", action="store_true", help="skipping pixels facing away")
    ap.add_argument("--threads", type=int, help="Tuning.threads (default: the default tuning)")
    ap.add_argument("--one-thread-row", action="store_true", help="a map 2048 row, 1 thread")
    args = ap.parse_args(argv)
    mesh = sphere_on_floor()
    rd = Renderer() if args.threads is None else Renderer(Tuning(threads=args.threads))
    print(f"Tuning.threads = {rd.tuning.threads}")
    if args.stages:
        stages(mesh, args.repeats, rd, args.warmup)
        return 0
    if args.skip:
        skip_study(mesh, args.repeats, rd)
        return 0
    rows = [
        ("none", scene("none"), rd),
        ("map 2048 (target)", scene("map", 2048), rd),
        ("map 1024", scene("map", 1024), rd),
        ("map 512", scene("map", 512), rd),
        ("ray", scene("ray"), rd),
    ]
    if args.target_only:
        rows = rows[:2]
    if args.one_thread_row:
        rows.append(("map 2048, 1 thread", scene("map", 2048), Renderer(Tuning(threads=1))))
    stage = [[] for _ in rows]

    def frame(i):
        _, sc, renderer = rows[i]
        img = render_mesh(sc, mesh, renderer=renderer)
        stage[i].append(img.timings.get("shadow", 0.0))

    for _ in range(args.warmup):
        for i in range(len(rows)):
            frame(i)
    for st in stage:
        st.clear()
    times = [[] for _ in rows]
    cpu = [[] for _ in rows]
    for _ in range(args.repeats):
        for i in range(len(rows)):
            t0, c0 = time.perf_counter(), time.process_time()
            frame(i)
            times[i].append(time.perf_counter() - t0)
            cpu[i].append(time.process_time() - c0)
    print(f"512 x 512 frames, {mesh.n_faces} faces, one directional light, {args.repeats} runs")
    print(
        f"{'frame':<20}{'med/min ms':>16}{'shadow stage ms':>17}{'ratio med/min':>15}"
        f"{'cpu ratio':>13}"
    )
    ratios = {}
    for (label, *_), ts, cs, st in zip(rows, times, cpu, stage, strict=True):
        med, low = statistics.median(ts), min(ts)
        # the median of the per-round ratios (each frame against the unshadowed one of its
        # own round: the load they shared) and the ratio of the minima
        pair = statistics.median(t / t0 for t, t0 in zip(ts, times[0], strict=True))
        ratios[label] = (pair, low / min(times[0]))
        cpu_pair = statistics.median(c / c0 for c, c0 in zip(cs, cpu[0], strict=True))
        print(
            f"{label:<20}{med * 1e3:>7.1f} /{low * 1e3:>6.1f}{statistics.median(st) * 1e3:>17.1f}"
            f"{pair:>8.2f} /{ratios[label][1]:>5.2f}{cpu_pair:>7.2f} /{min(cs) / min(cpu[0]):>5.2f}"
        )
    r_med, r_min = ratios["map 2048 (target)"]
    ok = min(r_med, r_min) <= TARGET
    print(f"target: map 2048 frame / unshadowed frame <= {TARGET}: {'met' if ok else 'MISSED'}")
    return 1 if (not ok and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main())
