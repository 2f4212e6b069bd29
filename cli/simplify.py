"""``meshlight simplify``: simplify a mesh file to a face budget and report what happened.

    meshlight simplify MESH (--faces N | --ratio R) [--method fast|meshlab|igl]
                       [--preserve-border] [--hausdorff igl|meshlab|none] -o OUT

Prints ``key: value`` lines on stdout: requested and achieved faces, the clean-up (welded
vertices, dropped zero-area faces), Euler characteristic and boundary loops before and after,
the backend's seconds, the two-sided Hausdorff distance against the input (max and mean, in
scene units and in % of the input's bounding-box diagonal) and the output path. The output
format follows OUT's extension.
"""

from __future__ import annotations

import argparse
from pathlib import Path

COMMAND = "simplify"
HELP = "simplify a mesh to a face count or ratio (fast | meshlab | igl) and report Hausdorff"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", type=Path, metavar="MESH", help="input mesh file (any trimesh format)")
    target = p.add_mutually_exclusive_group(required=True)
    target.add_argument("--faces", type=int, metavar="N", help="target face count")
    target.add_argument("--ratio", type=float, metavar="R", help="target fraction of the faces")
    p.add_argument(
        "--method", choices=("fast", "meshlab", "igl"), default="fast", help="backend (fast)"
    )
    p.add_argument(
        "--preserve-border", action="store_true", help="keep open borders (fast, meshlab)"
    )
    p.add_argument(
        "--hausdorff",
        choices=("igl", "meshlab", "none"),
        default="igl",
        help="how to measure the Hausdorff distance to the input (igl)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="output mesh file")


def run(args) -> int:
    from meshlight.geometry.hausdorff import hausdorff
    from meshlight.geometry.simplify import simplify
    from meshlight.io import load_mesh, save_mesh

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
        "seconds": f"{r.seconds:.6f}",
    }
    if args.hausdorff != "none":
        h = hausdorff(r.mesh, mesh, method=args.hausdorff)
        rows.update(
            {
                "hausdorff_max": f"{h.max:.6g}",
                "hausdorff_mean": f"{h.mean:.6g}",
                "hausdorff_max_pct": f"{h.max_pct:.6g}",
                "hausdorff_mean_pct": f"{h.mean_pct:.6g}",
            }
        )
    rows["output"] = args.output.resolve()
    for key, value in rows.items():
        print(f"{key}: {value}")
    return 0
