"""``meshlight simplify``: simplify a mesh file to a face budget and report what happened.

    meshlight simplify MESH (--faces N | --ratio R) [--method fast|meshlab|igl]
                       [--preserve-border] [--hausdorff igl|meshlab|none] -o OUT
    meshlight simplify --study DIR [--quick] [--resume] [--jobs N | --dask ADDR] [--timeout S]

Prints ``key: value`` lines on stdout: requested and achieved faces, the clean-up (welded
vertices, dropped zero-area faces), Euler characteristic and boundary loops before and after,
the backend's seconds, the two-sided Hausdorff distance against the input (max and mean, in
scene units and in % of the input's bounding-box diagonal), the normal deviation (degrees,
the input's vertex normals against the result's faces) and the output path; ``--json``
prints them as one object (numbers unrounded). The output format follows OUT's extension.

``--study DIR`` runs the simplification and silhouette study instead
(:mod:`meshlight.analysis.simplify_study`: backends x face ratios on pymeshlab's sample scans
and a fine sphere, uniform against adaptive silhouettes) on the study runner: each row in a
worker process under ``--timeout`` seconds (``--jobs`` processes, or a Dask cluster with
``--dask``), every finished row kept in DIR as it completes, and ``results.csv``,
``results.json``, ``charts/*.png`` and ``report.md`` written at the end; ``--quick`` runs a
small version of it, ``--resume`` finishes an interrupted study in DIR. Progress goes to
stderr; the summary (rows, failures, paths) to stdout, one object with ``--json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from meshlight.errors import UsageError
from meshlight.vocabulary import HAUSDORFF_METHODS, SIMPLIFY_METHODS

from .study import add_run_arguments, run_study

COMMAND = "simplify"
HELP = "simplify a mesh to a face count or ratio (fast | meshlab | igl) and report Hausdorff"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "mesh", type=Path, nargs="?", metavar="MESH", help="input mesh file (any trimesh format)"
    )
    target = p.add_mutually_exclusive_group()
    target.add_argument("--faces", type=int, metavar="N", help="target face count")
    target.add_argument("--ratio", type=float, metavar="R", help="target fraction of the faces")
    p.add_argument("--method", choices=SIMPLIFY_METHODS, default="fast", help="backend (fast)")
    p.add_argument(
        "--preserve-border", action="store_true", help="keep open borders (fast, meshlab)"
    )
    p.add_argument(
        "--hausdorff",
        choices=(*HAUSDORFF_METHODS, "none"),
        default="igl",
        help="how to measure the Hausdorff distance to the input (igl)",
    )
    p.add_argument("-o", "--output", type=Path, help="output mesh file")
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)
    g = p.add_argument_group("study (instead of MESH)")
    g.add_argument(
        "--study", type=Path, metavar="DIR", help="run the simplification study into DIR"
    )
    g.add_argument("--quick", action="store_true", help="a small study (about 30 rows)")
    g.add_argument(
        "--resume", action="store_true", help="continue the study in DIR: only missing rows"
    )
    add_run_arguments(g)
    g.add_argument("--timeout", type=float, metavar="S", help="seconds a row may take (300)")


def run(args) -> int:
    if args.study is not None:
        return _study(args)
    study_only = (
        ("--quick", args.quick),
        ("--resume", args.resume),
        ("--jobs", args.jobs != 1),
        ("--dask", args.dask),
        ("--timeout", args.timeout is not None),
    )
    for flag, given in study_only:
        if given:
            raise UsageError(f"simplify: {flag} applies to --study only")
    if args.mesh is None or args.output is None:
        raise UsageError("simplify: give MESH and -o OUT (or --study DIR)")
    if args.faces is None and args.ratio is None:
        raise UsageError("simplify: give a target, --faces N or --ratio R")
    return _simplify(args)


def _study(args) -> int:
    from meshlight.analysis.simplify_study import SimplifySpec, simplify_study

    given = (args.mesh, args.output, args.faces, args.ratio)
    if any(v is not None for v in given):
        raise UsageError(
            "simplify: --study DIR runs the study; it takes no MESH, -o, --faces or --ratio"
        )
    if args.resume:
        if args.quick or args.timeout is not None:
            raise UsageError(
                "simplify: --resume takes the study from DIR; drop --quick and --timeout"
            )
        spec = None
    else:
        timeout = 300.0 if args.timeout is None else args.timeout
        if not (timeout > 0):
            raise UsageError(f"simplify: --timeout must be > 0 seconds, got {timeout}")
        spec = SimplifySpec.quick(timeout) if args.quick else SimplifySpec.full(timeout)
    r = run_study(
        spec,
        args.study,
        args.resume,
        args,
        label="simplify study",
        run=simplify_study,
        hint=f"meshlight simplify --study {args.study} --resume",
        start=f"meshlight simplify --study {args.study}",
    )
    for row in r.failures:  # also in the report's Failures section
        print(f"{row.id}: {row.status}: {row.error}", file=sys.stderr)
    from meshlight_cli._report import emit

    rows = {
        "rows": len(r.rows),
        "failed": len(r.failures),
        "missing": len(r.missing),
        "report": r.report_path.resolve(),
        "results_csv": r.csv_path.resolve(),
        "results_json": r.json_path.resolve(),
        **{f"chart_{name}": path.resolve() for name, path in r.charts.items()},
    }
    if args.json:
        rows["failures"] = [{"id": x.id, "status": x.status, "error": x.error} for x in r.failures]
    emit(rows, args.json)
    return 0


def _simplify(args) -> int:
    from meshlight.geometry.hausdorff import hausdorff, normal_deviation_deg
    from meshlight.geometry.simplify import simplify
    from meshlight.io import load_mesh, save_mesh

    if args.faces is not None and args.faces < 1:  # (simplify's own errors exit 1)
        raise UsageError(f"simplify: --faces must be a positive integer, got {args.faces}")
    if args.ratio is not None and not 0.0 < args.ratio <= 1.0:
        raise UsageError(f"simplify: --ratio must lie in (0, 1], got {args.ratio:g}")
    mesh = load_mesh(args.mesh)
    r = simplify(
        mesh,
        faces=args.faces,
        ratio=args.ratio,
        method=args.method,
        preserve_border=args.preserve_border,
    )
    save_mesh(r.mesh, args.output)
    rows = {
        "mesh": mesh.name,
        "method": r.method,
        "input_faces": r.input_faces,
        "welded_vertices": r.welded_vertices,
        "dropped_faces": r.dropped_faces,
        "requested_faces": r.requested_faces,
        "achieved_faces": r.achieved_faces,
        "euler_before": r.euler_before,
        "euler_after": r.euler_after,
        "boundary_loops_before": r.boundary_loops_before,
        "boundary_loops_after": r.boundary_loops_after,
        "seconds": r.seconds,
    }
    if args.hausdorff != "none":
        h = hausdorff(r.mesh, mesh, method=args.hausdorff)
        rows.update(
            {
                "hausdorff_max": h.max,
                "hausdorff_mean": h.mean,
                "hausdorff_max_pct": h.max_pct,
                "hausdorff_mean_pct": h.mean_pct,
            }
        )
    dev = normal_deviation_deg(r.mesh, mesh)
    rows["normal_dev_mean_deg"] = dev["mean_deg"]
    rows["normal_dev_max_deg"] = dev["max_deg"]
    rows["output"] = args.output.resolve()
    from meshlight_cli._report import emit

    text = {k: f"{v:.6g}" for k, v in rows.items() if k.startswith("hausdorff")}
    text.update({k: f"{rows[k]:.4g}" for k in ("normal_dev_mean_deg", "normal_dev_max_deg")})
    text["seconds"] = f"{r.seconds:.6f}"
    emit(rows, args.json, text)
    return 0
