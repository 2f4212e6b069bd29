"""``meshlight demo``: the README's main job (``make demo``).

Runs the default study (data/studies/default.toml: the default scene's sphere over bases,
levels, normals, shading modes and reflection models) and leaves the tables, charts and the
report in one folder (default out/demo); then the small torus study beside it
(data/studies/torus.toml: every normals weighting on the torus's two tessellations) in
out/demo/torus. A previous demo in those folders is replaced, unless ``--resume`` continues
it. ``--study FILE`` (repeatable) runs those study files instead: the first in --out, the
others in --out/<their name>. Beside the studies it ray-traces a small shadowed scene
(data/scenes/shadows.toml to ``shadows.png``: a sphere on a floor that mirrors a quarter, a
point light's hard shadow and a rectangle light's soft one; skipped, with the reason, where
the ray engine is missing).
"""

from __future__ import annotations

import argparse
import os

COMMAND = "demo"
HELP = "run the default study on the default scene and write its report (make demo)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from meshlight.analysis.rows import THRESHOLDS

    from .study import add_run_arguments

    p.add_argument("--out", default="out/demo", metavar="DIR", help="folder (default out/demo)")
    p.add_argument(
        "--study",
        metavar="FILE",
        action="append",
        help="study file, repeatable (default: data/studies/default.toml, then torus.toml)",
    )
    p.add_argument(
        "--resume", action="store_true", help="continue the demo in --out instead of restarting"
    )
    add_run_arguments(p)
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)
    # the demo always prints the recommendation, with the study's own thresholds
    p.set_defaults(jobs=os.cpu_count() or 1, recommend=True, **{t.key: None for t in THRESHOLDS})


#: the demo's studies, in order (data/studies/, installed as meshlight.data)
DEMO_STUDIES = ("default.toml", "torus.toml")


def default_study_path(name: str = DEMO_STUDIES[0]):
    """A shipped study, data/studies/NAME (installed as meshlight.data)."""
    from meshlight.data import example_path

    return example_path(f"studies/{name}")


def run(args) -> int:
    import time
    from pathlib import Path

    from meshlight.analysis.runner import clear
    from meshlight.analysis.study_spec import StudySpec
    from meshlight.errors import MeshlightError

    from .study import print_summary, run_study, summary

    paths = [Path(p) for p in args.study] if args.study else [
        Path(default_study_path(name)) for name in DEMO_STUDIES
    ]  # fmt: skip
    for path in paths:
        if not path.exists():
            raise MeshlightError(f"{path}: no such study file; pass --study FILE")
    specs = [StudySpec.from_toml(path) for path in paths]  # all checked before any row runs
    _check_folders(paths, specs, Path(args.out))
    t0 = time.monotonic()
    results = []
    for i, spec in enumerate(specs):
        out = Path(args.out) if i == 0 else Path(args.out) / spec.name
        resume = args.resume and (out / "study.json").exists()
        if (out / "study.json").exists() and not resume:
            clear(out)
        label = "demo" if len(specs) == 1 else f"demo {i + 1}/{len(specs)} ({spec.name})"
        results.append(run_study(None if resume else spec, out, resume, args, label=label))
    shadows = shadowed_scene(Path(args.out) / "shadows.png")
    seconds = time.monotonic() - t0
    extra = {"seconds": seconds}
    if shadows is not None:
        extra["shadowed_scene"] = str(shadows)
    if len(results) > 1:  # the studies beside the first, by name
        extra["beside"] = {r.spec.name: summary(r, args) for r in results[1:]}
    print_summary(results[0], args, **extra)  # extra: in the JSON summary only
    if not args.json:
        for r in results[1:]:
            print(f"{r.spec.name} study:")
            print_summary(r, args)
        if shadows is not None:
            print(f"shadowed scene (ray traced): {shadows}")
        pages = [
            f"{r.report_path} or, in a browser, {r.report_path.with_suffix('.html')}"
            for r in results
        ]
        print(f"demo finished in {seconds:.1f} s; open {'; and '.join(pages)}")
    return 0


def _check_folders(paths, specs, out) -> None:
    """Each study after the first goes to ``out/<its name>``: refuse a name that is not a
    plain folder name, one of the first study's own folders or files (or the shadowed
    scene's picture), or another study's (the later one would clear the earlier one's
    rows)."""
    from meshlight.analysis.runner import FILES, FOLDERS
    from meshlight.errors import MeshlightError

    first = (*FOLDERS, *FILES, "shadows.png")

    seen: dict[str, object] = {}
    for path, spec in zip(paths[1:], specs[1:], strict=True):
        name, where = spec.name, f"{path}: name {spec.name!r}"
        if name in (".", "..") or any(sep in name for sep in "/\\"):
            problem = "is not a plain folder name"
        elif name in first:
            problem = "is one of the first study's own folders or files"
        elif name in seen:
            problem = f"is also {seen[name]}'s"
        else:
            seen[name] = path
            continue
        raise MeshlightError(
            f"{where} {problem}; a study beside the first is written to {out / '<name>'}: "
            'give it a name = "..." of its own'
        )


def shadowed_scene(path):
    """Ray-trace the example scene ``scenes/shadows.toml`` (a level-4 sphere on a floor) to
    ``path``; returns the path, or None (and says why on stderr) without the ray engine."""
    import sys

    from meshlight.assembly import render
    from meshlight.data import example_path
    from meshlight.renderer.raycast import engine_available
    from meshlight.scene import Scene

    ok, why = engine_available()
    if not ok:
        print(f"shadowed scene skipped: {why}", file=sys.stderr)
        return None
    return render(Scene.from_toml(example_path("scenes/shadows.toml"))).save(path)
