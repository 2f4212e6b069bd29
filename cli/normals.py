"""``meshlight normals``: compute vertex normals and write the mesh with them.

    meshlight normals MESH --weighting W [--crease-angle DEG] -o OUT

MESH is a mesh file or a sphere spec (see ``meshlight info``). W is uniform (the lecture's
plain average), area, angle, max (Nelson Max, exact on spheres), exact (spheres only) or
file (keep the file's normals). Faces meeting at a dihedral angle sharper than DEG degrees
(default 180: none) get separate normals. Prints one summary line on stdout, with the
number of normals that needed a fallback (``--json``: one object with those figures); the
fallback warning itself goes to stderr.
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

from meshlight.errors import UsageError
from meshlight.vocabulary import NORMAL_SOURCES

COMMAND = "normals"
HELP = "compute vertex normals (uniform, area, angle, max, exact, file) and save the mesh"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from meshlight_cli.info import MESH_HELP

    p.add_argument("mesh", metavar="MESH", help=MESH_HELP)
    p.add_argument(
        "--weighting", "-w", choices=NORMAL_SOURCES, default="uniform", help="default uniform"
    )
    p.add_argument(
        "--crease-angle",
        type=float,
        default=180.0,
        metavar="DEG",
        help="split normals where faces meet sharper than this, degrees (default 180: never)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="output mesh file")
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)


def run(args) -> int:
    from meshlight.geometry.normals import NormalFallbackWarning, compute_normals
    from meshlight.io import save_mesh
    from meshlight_cli._messages import print_warning
    from meshlight_cli._outputs import mesh_output
    from meshlight_cli.info import load_mesh_or_sphere

    if not 0.0 <= args.crease_angle <= 180.0:  # (compute_normals' range: its error exits 1)
        raise UsageError(
            f"normals: --crease-angle must be a number of degrees in [0, 180], got "
            f"{args.crease_angle:g}"
        )
    mesh_output(args.output)  # before computing: a bad or unwritable output fails at once
    mesh = load_mesh_or_sphere(args.mesh)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NormalFallbackWarning)
        result = compute_normals(mesh, args.weighting, args.crease_angle)
    fallbacks = 0
    for w in caught:
        if isinstance(w.message, NormalFallbackWarning):
            fallbacks += w.message.count
        print_warning(w.message)
    save_mesh(result, args.output)
    from meshlight.io import NORMAL_FORMATS, mesh_format

    ext = mesh_format(args.output)
    if ext not in NORMAL_FORMATS:  # (written as asked: positions and faces)
        kept = ", ".join(f".{e}" for e in NORMAL_FORMATS[:-1]) + f" or .{NORMAL_FORMATS[-1]}"
        print_warning(
            f"{args.output}: {ext.upper()} holds no vertex normals, so the file has none of "
            f"the {len(result.normals)} computed; write them to {kept}"
        )
    per = "per vertex" if result.normal_faces is None else "split at creases"
    if args.json:
        from meshlight_cli._report import emit

        rows = {
            "mesh": result.name,
            "weighting": args.weighting,
            "crease_angle_deg": args.crease_angle,
            "per_vertex": result.normal_faces is None,
            "normals": len(result.normals),
            "vertices": result.n_vertices,
            "faces": result.n_faces,
            "fallback_normals": fallbacks,
            "output": args.output.resolve(),
        }
        emit(rows, as_json=True)
        return 0
    print(
        f"{result.name}: {len(result.normals)} normals ({args.weighting}, {per}) for "
        f"{result.n_vertices} vertices, {result.n_faces} faces; fallback normals: {fallbacks} "
        f"-> {args.output}"
    )
    return 0
