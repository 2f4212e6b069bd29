"""meshlight's rasterizer against Mesa's llvmpipe, interleaved call by call (issue 15).

Prints the table of issue 15, ratio = meshlight time / Mesa time of the same frame:

  Gouraud, icosphere levels 0-3, 5, 7, 8 at 512 x 512 (targets: <= 2.5 at 0-3, <= 2 at 5,
  <= 1 at 7 and 8); Phong against Mesa's GLSL per-fragment Phong, levels 5-8 at 512 x 512
  (target <= 1); Gouraud and Phong level 5 at 2048 x 2048 (target: ratio <= 1.3 x the same
  case's ratio at 512 x 512). The fixed cost of a call: a level-0 Gouraud frame of 1 x 1
  pixel (target: meshlight's median under 1 ms). And the peak memory of a level-8
  2048 x 2048 Gouraud frame, each in a fresh subprocess (target: meshlight at most Mesa's
  + 20 %).

Fairness: meshlight is timed as ``render(scene, mesh)`` from the already prepared mesh (normals
attached); Mesa draws the same mesh from vertex buffer objects uploaded once (set-up not timed,
``gl_replay.OpenGLRenderer.draw``: glClear, glDrawElements, glFinish and glReadPixels of the
image). On a loaded machine absolute times drift from second to second, so the two are timed
alternately, one meshlight call then one Mesa call, and each ratio is taken pair by pair:
"median" is the median of the per-pair ratios, "min" the ratio of the two minima (the steadier
estimate under load). The garbage collector is off while a case's pairs are timed (one
collection before them). llvmpipe uses LP_NUM_THREADS threads (default one per core); the
value in force is printed.

Peak memory: a fresh process builds the mesh (prepare_mesh), then renders two frames with
meshlight (the second shows the buffer pool's steady state) or draws two with Mesa (context,
VBO upload and glReadPixels included); its peak resident memory (VmHWM) after the frames, and
after the mesh alone.

Run: .venv/bin/python benchmarks/vs_mesa.py [--repeats 9] [--quick] [--no-level8] [--strict]
[--no-memory | --memory-only] [--shading phong] [--tuning threaded_triangles=100000,...]
(--quick: the 1 x 1 frame, levels 0, 5 and one 2048 case, 5 repeats, no memory line;
--memory-only: the memory line alone; --shading: only that shading's cases, no memory line;
--strict: exit 1 if a target is missed; --tuning: meshlight renders with these fields of
``Tuning`` changed, e.g. ``threaded_triangles=100000,threaded_pixels=100000`` to measure two
threads on big frames, in the timed cases and the memory line alike; the output is the same
bits for any tuning).
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import time

from meshlight.assembly import prepare_mesh, render
from meshlight.errors import MeshlightError
from meshlight.renderer.context import Renderer
from meshlight.renderer.gl_replay import OpenGLRenderer, opengl_available
from meshlight.renderer.tuning import Tuning
from meshlight.scene import Scene


def _scene(level: int, size: int, shading: str) -> Scene:
    return Scene.from_dict(
        {
            "mesh": {"sphere": {"base": "icosahedron", "level": level}},
            "image": {"width": size, "height": size},
            "render": {"shading": shading},
        }
    )


def _tuning(text: str) -> dict[str, int]:
    """``--tuning``'s "name=value,..." as keyword arguments of ``Tuning`` (checked by it)."""
    fields = {}
    for item in filter(None, text.split(",")):
        name, _, value = item.partition("=")
        try:
            fields[name.strip()] = int(value.replace("_", ""))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{item!r} is not name=integer") from None
    try:
        Tuning(**fields)
    except (TypeError, MeshlightError) as e:  # (an unknown field, a value out of range)
        raise argparse.ArgumentTypeError(str(e)) from None
    return fields


def _interleaved(scene: Scene, repeats: int, renderer: Renderer) -> dict[str, float]:
    """Seconds of meshlight (drawing with ``renderer``) and Mesa, one call of each in turn,
    after one warm-up of each."""
    mesh = prepare_mesh(scene)
    ml, gl_times, ratios = [], [], []
    with OpenGLRenderer(scene, mesh) as gl:  # context, state and VBO upload: not timed
        render(scene, mesh, renderer=renderer)
        gl.draw()
        # no collection inside a timed call (it would be charged to it), and none just before
        # one either: after a full collection (cleared free lists, its walk of every object
        # through the caches) the next call is slower, 1.30 ms instead of 0.91 for a 1 x 1
        # frame (min of 40, load 5), a cost of the harness, not of either renderer
        gc.collect()
        gc.disable()
        try:
            for _ in range(repeats):
                t0 = time.perf_counter()
                render(scene, mesh, renderer=renderer)
                t1 = time.perf_counter()
                gl.draw()
                t2 = time.perf_counter()
                ml.append(t1 - t0)
                gl_times.append(t2 - t1)
                ratios.append((t1 - t0) / (t2 - t1))
        finally:
            gc.enable()
    return {
        "size": scene.image.width,
        "faces": mesh.n_faces,
        "ml_median": statistics.median(ml),
        "ml_min": min(ml),
        "gl_median": statistics.median(gl_times),
        "gl_min": min(gl_times),
        "ratio_median": statistics.median(ratios),
        "ratio_min": min(ml) / min(gl_times),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9, help="interleaved pairs per case")
    ap.add_argument("--quick", action="store_true", help="a few cases, 5 pairs")
    ap.add_argument("--no-level8", action="store_true", help="skip the level-8 cases")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a target is missed")
    ap.add_argument("--no-memory", action="store_true", help="skip the peak memory line")
    ap.add_argument("--memory-only", action="store_true", help="only the peak memory line")
    ap.add_argument(
        "--shading", choices=("gouraud", "phong"), help="only this shading's cases (no memory)"
    )
    ap.add_argument(
        "--tuning",
        type=_tuning,
        default={},
        help="meshlight's Tuning fields to change, name=value,... (e.g. threaded_pixels=100000)",
    )
    args = ap.parse_args(argv)
    renderer = Renderer(tuning=Tuning(**args.tuning))
    ok, why = opengl_available()
    if not ok:
        print(f"error: {why}", file=sys.stderr)
        return 2
    repeats = 5 if args.quick else args.repeats
    high = () if args.no_level8 else (8,)
    if args.quick:
        cases = [(0, 1, "gouraud"), (0, 512, "gouraud"), (5, 512, "gouraud")]
        cases += [(5, 512, "phong"), (5, 2048, "gouraud")]
    else:
        cases = [(0, 1, "gouraud")] + [(lv, 512, "gouraud") for lv in (0, 1, 2, 3, 5, 7, *high)]
        cases += [(lv, 512, "phong") for lv in (5, 6, 7, *high)]
        cases += [(5, 2048, "gouraud"), (5, 2048, "phong")]
    if args.shading is not None:
        cases = [c for c in cases if c[2] == args.shading]
    print(f"Mesa: {why}; LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', '(default)')}")
    print(f"load {os.getloadavg()[0]:.1f}")
    if args.tuning:
        print(f"meshlight's tuning: {renderer.tuning}")
    if args.memory_only:
        cases = []
    else:
        print(f"{repeats} interleaved pairs per case after one warm-up")
        print("seconds: median (minimum); ratio = meshlight / Mesa: median of the pairs' ratios")
        print("(ratio of the minima)\n")
        print(f"{'case':<24}{'faces':>9}{'meshlight':>20}{'Mesa':>20}{'ratio':>16}   target")
    results = {}
    for level, size, shading in cases:
        scene = _scene(level, size, shading)
        # (the 1 x 1 frame is cheap: ten times the pairs, for a steadier median)
        pairs = repeats * (10 if size == 1 else 1)
        r = results[level, size, shading] = _interleaved(scene, pairs, renderer)
        target = _target(level, size, shading, results)
        print(
            f"{f'{size}^2 level {level} {shading}':<24}{r['faces']:>9}"
            f"{r['ml_median']:>11.4f} ({r['ml_min']:.4f})"
            f"{r['gl_median']:>11.4f} ({r['gl_min']:.4f})"
            f"{r['ratio_median']:>8.2f} ({r['ratio_min']:.2f})   {_verdict(r, target)}",
            flush=True,
        )
    missed = [k for k, r in results.items() if _verdict(r, _target(*k, results)).endswith("MISSED")]
    no_memory = args.quick or args.no_memory or args.no_level8 or args.shading
    if args.memory_only or not no_memory:
        mem = {who: _peak_memory(who, 8, 2048, args.tuning) for who in ("meshlight", "mesa")}
        ml, gl = (mem[w]["after_frames_kb"] / 1024 for w in ("meshlight", "mesa"))
        ok = ml <= 1.2 * gl
        if cases:
            print()
        print(
            f"peak memory, 2048^2 level 8 gouraud (VmHWM, MB, after the mesh -> after two "
            f"frames): meshlight {mem['meshlight']['after_mesh_kb'] / 1024:.0f} -> {ml:.0f}, "
            f"Mesa {mem['mesa']['after_mesh_kb'] / 1024:.0f} -> {gl:.0f}; ratio {ml / gl:.2f}"
            f"   <= 1.20 {'ok' if ok else 'MISSED'}"
        )
        missed += [] if ok else ["memory"]
    return 1 if args.strict and missed else 0


_MEMORY_CHILD = """
import json, resource
from benchmarks.vs_mesa import _scene
from meshlight.assembly import prepare_mesh, render
from meshlight.renderer.context import Renderer
from meshlight.renderer.tuning import Tuning


def peak_kb():
    # VmHWM: the peak of this process's own memory (ru_maxrss keeps the parent's peak across
    # fork and exec, and this benchmark's parent is big by then)
    try:
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


scene = _scene({level}, {size}, "gouraud")
mesh = prepare_mesh(scene)
after_mesh = peak_kb()
if {who!r} == "meshlight":
    renderer = Renderer(tuning=Tuning(**{tuning!r}))
    render(scene, mesh, renderer=renderer)
    render(scene, mesh, renderer=renderer)
else:
    from meshlight.renderer.gl_replay import OpenGLRenderer
    with OpenGLRenderer(scene, mesh) as gl:
        gl.draw()
        gl.draw()
print(json.dumps({{"after_mesh_kb": after_mesh, "after_frames_kb": peak_kb()}}))
"""


def _peak_memory(who: str, level: int, size: int, tuning: dict[str, int]) -> dict:
    """Peak memory (kB, VmHWM) of a fresh process after building the mesh and after two
    frames drawn by ``who`` ("meshlight", with ``Tuning(**tuning)``, or "mesa")."""
    code = _MEMORY_CHILD.format(who=who, level=level, size=size, tuning=tuning)
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=root
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def _target(level: int, size: int, shading: str, results: dict) -> float | None:
    """Issue 15's bound on the median ratio of one case (None: no target; the 1 x 1 frame's
    bound is on meshlight's time, ``_verdict``)."""
    if size == 1:
        return None
    if size != 512:
        base = results.get((level, 512, shading))
        return None if base is None else 1.3 * base["ratio_median"]
    if shading == "phong":
        return 1.0 if level >= 5 else None
    if level <= 3:
        return 2.5
    return {5: 2.0, 7: 1.0, 8: 1.0}.get(level)


FIXED_COST = 1e-3
"""Issue 15's bound on meshlight's fixed cost per call (seconds): the 1 x 1 frame's median."""


def _verdict(r: dict, target: float | None) -> str:
    if r["size"] == 1:
        ok = r["ml_median"] < FIXED_COST
        return f"< {FIXED_COST * 1e3:.0f} ms (meshlight) " + ("ok" if ok else "MISSED")
    if target is None:
        return "-"
    return f"<= {target:.2f} " + ("ok" if r["ratio_median"] <= target else "MISSED")


if __name__ == "__main__":
    raise SystemExit(main())
