"""``meshlight study``: run a tessellation-quality study (a study file, flags, or both).

    meshlight study data/studies/default.toml --out out/study --jobs 2
    meshlight study --scene scene.toml --base icosahedron,uv --level 0,1,2,3 \\
        --shading flat,gouraud,phong --out out/s
    meshlight study --scene scene.toml --level 1,2,3 --shading phong \\
        --refine-silhouette none,0.5 --out out/r      # coarse meshes, refined outlines
    meshlight study --surface sphere,torus:1:0.25 --base uv --uv 8x32,16x64 \
        --normals max,exact --out out/t                     # another surface
    meshlight study --mesh scan.ply --scene view.toml --simplify 0.2,0.05 \
        --refine-silhouette none,0.5 --out out/m            # how far can scan.ply go?
    meshlight study --resume out/s --recommend          # finish an interrupted study
    meshlight study --resume out/s --recommend --sbc 1  # recommend again, other thresholds
    meshlight study spec.toml --out out/s --dask local:4      # or --dask tcp://HOST:8786
    meshlight study --shadows --out out/shadows        # shadow maps against shadow rays

``--shadows`` runs the shadow study instead (``meshlight.analysis.shadow_study``: map size,
bias, slope bias, filtering, light type and angle against ray-traced shadows; ``--full``
for the whole grid, else a sweep of about 30 rows); it takes no study file or axis flags.

``--mesh FILE`` studies a mesh of one's own (``meshlight.analysis.mesh_study``): every
installed simplification backend (or ``--methods``) at each ``--simplify`` ratio, with and
without silhouette refinement onto the original (``--refine-silhouette``), in the scene's
view and size (``--scene``; without one the default scene aimed at the mesh), against the
original rendered Phong and supersampled; the recommendation is the fewest faces within the
thresholds.

Every finished row is on disk as soon as it completes; Ctrl-C (or SIGTERM) stops cleanly
and ``--resume DIR`` computes only the missing rows. The thresholds (``--sbc``,
``--silhouette-px``, ``--rms``) are not part of the rows: with ``--resume`` they change the
printed recommendation only (the report keeps the study's own).
"""

from __future__ import annotations

import argparse
import sys

COMMAND = "study"
HELP = "sweep tessellations and shading modes against the exact reference; CSV, charts, report"

_SHOW_FAILURES = 10


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", nargs="?", help="study file (TOML); flags below override it")
    p.add_argument("--out", metavar="DIR", help="study folder to create")
    p.add_argument(
        "--resume", metavar="DIR", help="continue the study in DIR: compute only missing rows"
    )
    add_run_arguments(p)
    from meshlight.analysis.axes import AXES

    m = p.add_argument_group("a mesh of one's own (with --mesh; see above)")
    m.add_argument("--mesh", metavar="FILE", help="study simplifications of this mesh file")
    m.add_argument(
        "--methods", metavar="LIST", help="simplification backends (default: every installed)"
    )
    m.add_argument(
        "--fit", action="store_true", help="aim the --scene camera at the mesh (as without one)"
    )

    g = p.add_argument_group("axes (comma-separated lists; override the study file)")
    g.add_argument(
        "--scene",
        metavar="FILE",
        help="base scene file (scene_file); without it and a study file, the default scene of "
        "meshlight shade",
    )
    for axis in AXES:
        g.add_argument(f"--{axis.flag}", dest=axis.name, metavar=axis.metavar, help=axis.help)
    g.add_argument("--repeats", type=int, help="renders per row (timings are the median)")
    g.add_argument("--timeout", type=float, help="seconds a row may take")
    g.add_argument("--no-images", action="store_true", help="keep no per-row images")
    add_recommend_arguments(p)
    g = p.add_argument_group("the shadow study (instead of a tessellation study)")
    g.add_argument(
        "--shadows", action="store_true", help="run the shadow study (maps against shadow rays)"
    )
    g.add_argument("--full", action="store_true", help="with --shadows: the whole grid")
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """--jobs and --dask (shared with ``meshlight demo``)."""
    p.add_argument(
        "--jobs", type=int, default=1, metavar="N", help="rows in parallel local processes"
    )
    p.add_argument(
        "--dask",
        metavar="ADDR",
        help="run rows on Dask: tcp://HOST:8786 joins a scheduler, local:N starts N workers "
        '(needs pip install "meshlight[dask]")',
    )


def add_recommend_arguments(p: argparse.ArgumentParser) -> None:
    from meshlight.analysis.rows import THRESHOLDS

    g = p.add_argument_group("recommendation")
    g.add_argument(
        "--recommend",
        action="store_true",
        help="print the cheapest configuration meeting the thresholds, and the runner-up",
    )
    for t in THRESHOLDS:
        unit = t.unit_name.replace("%", "%%")  # argparse formats help with %
        g.add_argument(
            f"--{t.key.replace('_', '-')}",
            dest=t.key,
            type=float,
            help=f"max {t.description} in {unit} (default {t.default * t.scale:g})",
        )


def flag_changes(args) -> dict:
    """The study-file keys and axes given by flags."""
    from meshlight.analysis.axes import AXES

    axes = {
        a.name: a.values.parse(getattr(args, a.name), a.flag)
        for a in AXES
        if getattr(args, a.name) is not None  # ("" is an empty list: parse refuses it)
    }
    changes: dict = {}
    if axes:
        changes["axes"] = axes
    changes.update(measuring(args))
    thresholds = thresholds_from(args)
    if thresholds:
        changes["thresholds"] = thresholds
    return changes


def measuring(args) -> dict:
    """How rows are measured, as given by flags: ``repeats``, ``timeout``, ``images`` (a
    usage error naming the flag unless a count >= 1, seconds finite and > 0)."""
    import math

    from meshlight.errors import UsageError

    if args.repeats is not None and args.repeats < 1:
        raise UsageError(f"--repeats: give a number of renders of 1 or more, got {args.repeats}")
    if args.timeout is not None and not (math.isfinite(args.timeout) and args.timeout > 0):
        raise UsageError(
            f"--timeout: give a finite number of seconds above 0, got {args.timeout:g}"
        )
    given = {"repeats": args.repeats, "timeout": args.timeout}
    out = {k: v for k, v in given.items() if v is not None}
    if args.no_images:
        out["images"] = False
    return out


def thresholds_from(args) -> dict:
    """The thresholds given by flags (given in the flags' units, SBC in %; returned as the
    rows' fractions): each a usage error naming its flag unless finite and > 0, then checked
    as a study file's ``[thresholds]``."""
    import math

    from meshlight.analysis.rows import THRESHOLDS
    from meshlight.analysis.study_spec import Thresholds
    from meshlight.errors import UsageError
    from meshlight.scene import build_table

    given = {}
    for t in THRESHOLDS:
        value = getattr(args, t.key, None)
        if value is None:
            continue
        if not (math.isfinite(value) and value > 0.0):
            raise UsageError(
                f"--{t.key.replace('_', '-')}: give a finite number above 0 (in "
                f"{t.unit_name}), got {value:g}"
            )
        given[t.key] = value / t.scale
    build_table(Thresholds, given, origin="the command line")
    return given


def build_spec(args):
    """The StudySpec from the study file and/or flags (None with --resume and no file)."""
    from pathlib import Path

    from meshlight.analysis.study_spec import StudySpec
    from meshlight.errors import UsageError
    from meshlight.scene import CheckError
    from meshlight.scene.toml import read_toml

    changes = flag_changes(args)
    if args.resume:
        changes.pop("thresholds", None)  # not part of the rows: they only re-recommend
        if changes or args.scene:
            raise UsageError(
                "--resume takes the study from its folder; drop the axis / repeats / "
                "images flags (start a new --out folder to change them)"
            )
        return StudySpec.from_toml(args.spec) if args.spec else None
    data: dict = {}
    base_dir, source = Path.cwd(), "the command line"
    if not (args.spec or args.scene):  # flags only: the default scene, as `meshlight shade`
        from meshlight.data import DEFAULT_SCENE

        data["scene_file"] = str(DEFAULT_SCENE)
    if args.spec:
        path = Path(args.spec)
        data = read_toml(path, "study file")
        base_dir, source = path.resolve().parent, str(path)
    if args.scene:
        data["scene_file"] = str(Path(args.scene).resolve())
    # the axes that flags gave, by their keys (a bad value is the flag's to name)
    given = {f"axes.{k}": k for k in changes.get("axes", {})}
    for key in ("axes", "thresholds"):  # the flags' keys over the file's (checked after)
        if key in changes:
            table = data.get(key, {})
            data[key] = {**table, **changes.pop(key)} if isinstance(table, dict) else table
    data.update(changes)
    try:
        return StudySpec.from_dict(data, base_dir=base_dir, source=source)
    except CheckError as e:  # a flag's value out of its key's range: the flag's usage error
        key = next((k for k in given if e.key == k or e.key.startswith(f"{k}.")), None)
        if key is None:
            raise
        from meshlight.analysis.axes import BY_NAME

        raise UsageError(f"--{BY_NAME[given[key]].flag}: {e.problem}") from None


def run_study(spec, out, resume: bool, args, label: str = "study", run=None, hint=None, start=None):
    """Run ``run(spec, out, jobs=, dask=, resume=, progress=)`` (default: the tessellation
    study) with a progress bar; Ctrl-C / SIGTERM stop cleanly (exit 130) with ``hint``, the
    command that resumes (default ``meshlight study --resume OUT``), also named when a new
    study's folder holds one already; ``start`` is the command that starts one (default
    ``meshlight study ... --out OUT``), named when there is none to resume. The folder
    ``out`` is checked writable (and made) first; one made here is removed again when the
    study fails before writing anything into it (a bad --dask address, say)."""
    from pathlib import Path

    from meshlight.analysis.study import study
    from meshlight.errors import MeshlightError, UsageError
    from meshlight.files import check_writable_folder

    from ._progress import ProgressBar

    if args.jobs < 1:  # (the executor's MeshlightError would exit 1)
        raise UsageError(f"--jobs: give a positive number of worker processes, got {args.jobs}")
    run = run or study
    hint = hint or f"meshlight study --resume {out}"
    made = not Path(out).exists()
    check_writable_folder(out)  # a file in the way or a read-only folder: before any row runs
    try:  # (Ctrl-C and SIGTERM raise KeyboardInterrupt: main's _InterruptWatch)
        held = (Path(out) / "study.json").exists()  # (the runner's words are the API's)
        if resume and not held:
            raise MeshlightError(
                f"{out}: no study.json there, so no study to resume; start one with "
                f"{start or f'meshlight study ... --out {out}'}"
            )
        if not resume and held:
            raise MeshlightError(
                f"{out} already holds a study; continue it with {hint}, or choose another folder"
            )
        with ProgressBar(label) as bar:
            return run(
                spec, out, jobs=args.jobs, dask=args.dask, resume=resume, progress=bar.update
            )
    except MeshlightError:
        if made and not any(p.is_file() for p in Path(out).rglob("*")):
            import shutil

            shutil.rmtree(out, ignore_errors=True)  # (only empty folders in it)
        raise
    except KeyboardInterrupt:
        print(
            f"interrupted: finished rows are kept in {out}; continue with {hint}",
            file=sys.stderr,
        )
        raise SystemExit(130) from None


def mesh_answer(result, args) -> tuple[dict | None, str]:
    """A mesh study's recommendation: the row (flat) with the fewest faces within the
    thresholds (the study's, with the flags' over them), or None, and its words."""
    from meshlight.analysis.mesh_report import recommend_mesh, row_words

    thresholds = {**result.spec.thresholds, **thresholds_from(args)}
    best = recommend_mesh([r.flat() for r in result.rows], thresholds)
    return best, "no row meets the thresholds" if best is None else row_words(best)


def summary(result, args) -> dict:
    """The summary as one JSON-ready dict: row counts, every failure, the files, and the
    recommendation if asked: a mesh study's (``mesh_answer``: the row as its flat dict, or
    null, and its words), another's (``Recommendation.to_dict``, and the ``rule`` that
    chose it)."""
    from meshlight.analysis.mesh_study import MeshStudySpec
    from meshlight.analysis.recommend import noise_words, recommend

    failures = result.failures
    html = result.report_path.with_suffix(".html")
    out = {
        "rows": len(result.rows),
        "ok": len(result.rows) - len(failures),
        "failed": len(failures),
        "failures": [
            {"id": r.id, "params": r.params, "status": r.status, "error": r.error} for r in failures
        ],
        "table": result.csv_path,
        "json": result.json_path,
        "charts": dict(result.charts),
        "report": result.report_path,
        "page": html if html.exists() else None,
    }
    if not getattr(args, "recommend", False):
        return out
    if isinstance(result.spec, MeshStudySpec):
        best, words = mesh_answer(result, args)
        out.update(recommendation=best, recommendation_words=words)
        return out
    flat = [r.flat() for r in result.rows]
    thresholds = {**result.spec.thresholds, **thresholds_from(args)}
    out["recommendation"] = [rec.to_dict() for rec in recommend(flat, thresholds)]
    out["rule"] = noise_words(flat)
    return out


def print_summary(result, args, **extra) -> None:
    """Where everything is (stdout), failures, and the recommendation if asked (a mesh
    study's: the fewest faces within the thresholds); with ``args.json`` the ``summary``
    (and ``extra``) as one JSON object instead."""
    from meshlight.analysis.mesh_study import MeshStudySpec
    from meshlight.analysis.recommend import recommend

    if getattr(args, "json", False):
        from meshlight_cli._report import emit

        emit({**summary(result, args), **extra}, as_json=True)
        return
    failures = result.failures
    print(f"rows: {len(result.rows) - len(failures)} ok, {len(failures)} failed")
    for r in failures[:_SHOW_FAILURES]:
        params = ", ".join(f"{k} {v}" for k, v in r.params.items() if v is not None)
        print(f"  failed {r.id} ({params}): {r.status}: {r.error}")
    if len(failures) > _SHOW_FAILURES:
        print(f"  ... and {len(failures) - _SHOW_FAILURES} more (all in the report)")
    print(f"table:  {result.csv_path}")
    print(f"json:   {result.json_path}")
    for path in result.charts.values():
        print(f"chart:  {path}")
    print(f"report: {result.report_path}")
    html = result.report_path.with_suffix(".html")
    if html.exists():
        print(f"page:   {html}")
    if getattr(args, "recommend", False) and isinstance(result.spec, MeshStudySpec):
        best, words = mesh_answer(result, args)
        print(words if best is None else f"fewest faces within the thresholds: {words}")
    elif getattr(args, "recommend", False):
        from meshlight.analysis.recommend import noise_words

        flat = [r.flat() for r in result.rows]
        thresholds = {**result.spec.thresholds, **thresholds_from(args)}
        answers = [rec.describe() for rec in recommend(flat, thresholds)]
        print("\n".join(answers) or "No successful rows to recommend from.")
        print(noise_words(flat))


#: the axis flags a mesh study takes (the face ratios, the refinement bounds, the size)
_MESH_AXES = ("simplify", "refine_silhouette", "size")


def build_mesh_spec(args):
    """The MeshStudySpec of ``--mesh`` (None with --resume)."""
    from pathlib import Path

    from meshlight.analysis.axes import AXES, NONE, Choice
    from meshlight.analysis.mesh_study import BOUNDS_PX, RATIOS, MeshStudySpec
    from meshlight.analysis.rows import DEFAULT_THRESHOLDS
    from meshlight.errors import UsageError
    from meshlight.scene.toml import read_toml
    from meshlight.vocabulary import SIMPLIFY_METHODS

    others = [
        a.flag for a in AXES if a.name not in _MESH_AXES and getattr(args, a.name) is not None
    ]
    if args.spec or others:
        given = f"--{others[0]}" if others else "a study file"
        raise UsageError(
            f"--mesh studies the mesh's simplifications; {given} is for tessellation studies "
            "(--mesh takes --scene, --simplify, --refine-silhouette, --size, --methods, --fit)"
        )
    axes = {a.name: _mesh_flag(a, getattr(args, a.name)) for a in AXES
            if a.name in _MESH_AXES and getattr(args, a.name) is not None}  # fmt: skip
    scene = None
    if args.scene:
        from meshlight.scene import Scene

        if Scene.from_toml(args.scene).objects:  # (its own problems, in its own name)
            raise UsageError(
                f"--scene {args.scene}: has [[objects]]; a mesh study draws the mesh alone, as "
                "a scene's one [mesh]: give a scene without [[objects]] (its camera, image, "
                "lights and material are used)"
            )
        scene = read_toml(args.scene)
    if "size" in axes:
        if len(axes["size"]) != 1:
            raise UsageError("--size: a mesh study renders at one size, e.g. --size 256")
        scene = dict(scene or {})
        scene["image"] = {**scene.get("image", {}), "width": axes["size"][0],
                          "height": axes["size"][0]}  # fmt: skip
    options = {
        "ratios": tuple(r for r in axes.get("simplify", RATIOS) if r != NONE),
        "bounds_px": tuple(axes.get("refine_silhouette", BOUNDS_PX)),
        "thresholds": {**DEFAULT_THRESHOLDS, **thresholds_from(args)},
        "source": "the command line",
    }
    if args.methods is not None:
        if not args.methods.replace(",", "").strip():  # ("" is not "every installed backend")
            raise UsageError(f"--methods: name at least one of {', '.join(SIMPLIFY_METHODS)}")
        options["methods"] = tuple(Choice(SIMPLIFY_METHODS).parse(args.methods, "methods"))
    names = {"timeout": "timeout_s"}  # the spec's field names
    options.update({names.get(k, k): v for k, v in measuring(args).items()})
    base_dir = Path(args.scene).resolve().parent if args.scene else None
    fit = True if args.fit else None
    return MeshStudySpec.for_mesh(args.mesh, scene, fit=fit, base_dir=base_dir, **options)


def _mesh_flag(axis, text: str) -> list:
    """A mesh study's axis flag's values, each checked at the axis's scene key (a usage
    error naming the flag: the spec's would name its field, as a bad study file)."""
    from meshlight.analysis.axes import NONE
    from meshlight.errors import UsageError
    from meshlight.scene import CheckError, check_value

    values = axis.values.parse(text, axis.flag)
    for v in values:
        for key in axis.scene if v != NONE else ():
            try:
                check_value(key, v)
            except CheckError as e:
                raise UsageError(f"--{axis.flag}: {e.problem}") from None
    return values


def _held(out) -> str:
    """The kind of study a folder holds ("tessellation" when it does not say)."""
    import json
    from pathlib import Path

    try:
        return json.loads((Path(out) / "study.json").read_text()).get("study", "tessellation")
    except (OSError, ValueError, AttributeError):
        return "tessellation"  # the runner says what is wrong with the folder


def run(args) -> int:
    from meshlight.errors import UsageError

    if bool(args.out) == bool(args.resume):
        raise UsageError("give exactly one of --out DIR (a new study) or --resume DIR")
    out = args.resume or args.out
    if args.shadows:  # (which refuses threshold flags whatever their values)
        return _shadow_study(args, out)
    thresholds_from(args)  # (checked before any row runs; --resume only re-recommends)
    if args.full:
        raise UsageError("--full belongs to the shadow study: give --shadows too")
    mesh_study = args.mesh is not None or (args.resume and _held(args.resume) == "mesh")
    if mesh_study:
        from meshlight.analysis.mesh_study import mesh_study as run_mesh

        if args.resume and (args.mesh or args.spec):
            raise UsageError("--resume takes the mesh study from its folder; drop --mesh")
        spec = None if args.resume else build_mesh_spec(args)
        result = run_study(spec, out, bool(args.resume), args, run=run_mesh)
        print_summary(result, args)
        return 0
    spec = build_spec(args)
    result = run_study(spec, out, bool(args.resume), args)
    print_summary(result, args)
    return 0


def _shadow_study(args, out) -> int:
    from meshlight.analysis.rows import THRESHOLDS
    from meshlight.analysis.shadow_study import ShadowSpec, shadow_study
    from meshlight.errors import UsageError

    # (threshold flags refused by their presence, before flag_changes checks their values)
    thresholds = any(getattr(args, t.key, None) is not None for t in THRESHOLDS)
    changes = {} if thresholds else flag_changes(args)
    changes = {k: v for k, v in changes.items() if k != "timeout"}
    if args.spec or args.scene or thresholds or changes or args.recommend:
        raise UsageError(
            "--shadows runs the shadow study: it takes no study file, --scene, axis, "
            "repeats, threshold or --recommend flags (its report recommends a map)"
        )
    spec = None
    if args.resume:
        if args.full or args.timeout is not None:
            raise UsageError(
                "--resume takes the shadow study from its folder; drop --full / --timeout"
            )
    else:
        timeout = 120.0 if args.timeout is None else args.timeout
        spec = ShadowSpec.full(timeout) if args.full else ShadowSpec.quick(timeout)
    result = run_study(
        spec,
        out,
        bool(args.resume),
        args,
        label="shadow study",
        run=shadow_study,
        hint=f"meshlight study --shadows --resume {out}",
        start=f"meshlight study --shadows --out {out}",
    )
    print_summary(result, args)
    return 0
