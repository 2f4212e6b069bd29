"""Ray-casting throughput: meshlight's API against raw embreex on the same rays, in one run.

Target (issue 12): meshlight's intersection throughput is at least half of raw embreex's
(ratio = raw time / meshlight time >= 0.5) on every workload.

Workloads, on icosphere level 5 (20 k faces) over a 4 x 4 floor (2 objects):
- primary: the 512 x 512 camera rays of a view of the scene (coherent), nearest hit;
- shadow: from those rays' hit points toward a point light, occlusion (any hit) with the
  segment ending at the light;
- random: 512 x 512 rays between random points around the scene (incoherent), nearest hit.

Fairness: raw embreex is timed as its users call it at its fastest: one committed
``EmbreeScene`` holding both meshes, built in robust mode as meshlight's (watertight edges;
it traces about 1.17x slower than the default here, median of 9 interleaved pairs on each
workload, so the default would not be the same work), ``scene.run(origins, directions,
output=True)`` (or ``query="OCCLUDED"``) on float32 C-contiguous arrays made before timing
(the conversion is not charged to it). meshlight is timed through its public API from
float64 arrays, everything included: input checks, normalising the directions, the float32
copies, the mapping to objects and faces and the ``Hits`` arrays (distance, object, face,
barycentric). Its default runs big batches in threads (embreex's ``run`` is one thread); the
"1 thread" rows hold meshlight to one thread too, the like-for-like comparison. Calls are
interleaved (raw, meshlight, raw, ...) after a warm-up; medians and minima of --repeats
calls are printed, with the median of the per-pair ratios (raw call i / meshlight call i)
and the ratio of the minima. The machine may be shared: the pairs and the minima are the
steadier figures then.

Run: .venv/bin/python benchmarks/raycast.py [--repeats 9] [--strict]
(--strict: exit status 1 if a target is missed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

from meshlight.camera import CameraMatrices
from meshlight.geometry.sphere import sphere
from meshlight.mesh import Mesh
from meshlight.renderer import raycast as rc
from meshlight.renderer.context import Renderer
from meshlight.scene import Scene

TARGET = 0.5


def _objects() -> list[Mesh]:
    ball = sphere("icosahedron", level=5)
    V = np.array([[-2.0, -1.0, -2.0], [2.0, -1.0, -2.0], [2.0, -1.0, 2.0], [-2.0, -1.0, 2.0]])
    floor = Mesh(V, np.array([[0, 2, 1], [0, 3, 2]]), name="floor")
    return [ball, floor]


def _workloads(scene: rc.RayScene) -> dict[str, tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """name -> (query, origins (n, 3), directions (n, 3), t_max (n,)), float64."""
    view = Scene.from_dict(
        {"camera": {"eye": [0.0, 1.5, 4.0]}, "image": {"width": 512, "height": 512}}
    )
    camera = CameraMatrices.from_camera(view.camera, 512, 512)
    eye, d = camera.pixel_rays()
    d = d.reshape(-1, 3)
    o = np.broadcast_to(eye, d.shape).copy()
    out = {"primary": ("intersect", o, d, np.full(len(d), np.inf))}
    hits = scene.intersect(o, d)
    p = scene.points(hits)[hits.hit]
    light = np.array([2.0, 4.0, 3.0])
    to_light = light - p
    length = np.linalg.norm(to_light, axis=1)
    start = p + to_light / length[:, None] * 1e-4  # off the surface
    out["shadow"] = ("occluded", start, to_light, length - 1e-4)
    rng = np.random.default_rng(0)
    a = rng.uniform(-2.5, 2.5, (512 * 512, 3))
    b = rng.uniform(-2.5, 2.5, (512 * 512, 3))
    out["random"] = ("intersect", a, b - a, np.full(len(a), np.inf))
    return out


def _interleaved(fns: list, repeats: int) -> list[list[float]]:
    """Seconds of each call of each fn, called in turn ``repeats`` times after a warm-up
    (call i of one fn ran just before or after call i of the others)."""
    for fn in fns:
        fn()
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, ts in zip(fns, times, strict=True):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
    return times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--strict", action="store_true", help="exit 1 if a target is missed")
    args = ap.parse_args(argv)

    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    objects = _objects()
    ours = rc.RayScene(objects)
    raw = rtcore_scene.EmbreeScene(robust=True)  # as RayScene builds its own
    for m in objects:
        TriangleMesh(raw, m.vertices.astype(np.float32), m.faces.astype(np.int32))
    raw.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32))  # commit (build BVH)

    tuning = ours.renderer.tuning
    print(
        f"ray casting, {sum(m.n_faces for m in objects)} faces in {len(objects)} objects; "
        f"{os.cpu_count()} cores, meshlight threads {tuning.threads} "
        f"(batches >= {tuning.threaded_rays})"
    )
    by_threads = {
        n: rc.RayScene(objects, renderer=Renderer(tuning=replace(tuning, threads=n)))
        for n in {tuning.threads, 1}
    }
    print(
        f"{'workload':<22}{'rays':>8}  {'raw embreex med/min':>20}  {'meshlight med/min':>18}"
        f"  {'ratio pairs/min':>14}  {'Mrays/s (raw, ml)':>18}"
    )
    missed = []
    for name, (query, o, d, t_max) in _workloads(ours).items():
        unit = d / np.linalg.norm(d, axis=1, keepdims=True)
        o32, d32 = o.astype(np.float32), unit.astype(np.float32)
        far32 = t_max.astype(np.float32)
        if query == "occluded":

            def run_raw(o32=o32, d32=d32, far32=far32):
                raw.run(o32, d32, dists=far32.copy(), query="OCCLUDED")

            def run_ours(scene, o=o, d=d, t_max=t_max):
                scene.occluded(o, d, t_max=t_max)
        else:

            def run_raw(o32=o32, d32=d32, far32=far32):
                raw.run(o32, d32, dists=far32.copy(), output=True)

            def run_ours(scene, o=o, d=d):
                scene.intersect(o, d)

        for label, n_threads in ((name, tuning.threads), (f"{name}, 1 thread", 1)):
            scene = by_threads[n_threads]
            raw_t, ml_t = _interleaved(
                [run_raw, lambda scene=scene, run_ours=run_ours: run_ours(scene)], args.repeats
            )
            raw_med, raw_min = statistics.median(raw_t), min(raw_t)
            ml_med, ml_min = statistics.median(ml_t), min(ml_t)
            ratio_med = statistics.median(r / m for r, m in zip(raw_t, ml_t, strict=True))
            ratio_min = raw_min / ml_min
            print(
                f"{label:<22}{len(o):>8}  {raw_med * 1e3:>9.1f} /{raw_min * 1e3:>7.1f} ms"
                f"  {ml_med * 1e3:>8.1f} /{ml_min * 1e3:>6.1f} ms"
                f"  {ratio_med:>6.2f} /{ratio_min:>5.2f}"
                f"  {len(o) / raw_min / 1e6:>8.2f}, {len(o) / ml_min / 1e6:>5.2f}"
            )
            if n_threads == tuning.threads and max(ratio_med, ratio_min) < TARGET:
                missed.append(f"{label}: ratio {ratio_med:.2f} (median) < {TARGET}")
    print(f"target: ratio (raw time / meshlight time) >= {TARGET} on every workload")
    for m in missed:
        print("MISSED", m)
    return 1 if (missed and args.strict) else 0


if __name__ == "__main__":
    sys.exit(main())
