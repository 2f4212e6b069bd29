"""``meshlight subdivide``: build a sphere, or subdivide a mesh file, and save the result.

    meshlight subdivide BASE [--level K | --frequency N | --stacks S --slices L]
                        [--radius R] [--max-faces N] -o OUT
    meshlight subdivide --mesh PATH [--levels K] [--scheme midpoint|loop] [--max-faces N] -o OUT

Prints the mesh name, V, E, F, the Euler characteristic and the output path on stdout, one
``key: value`` per line (``--json``: one object). The output format follows OUT's
extension.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from meshlight.errors import UsageError
from meshlight.vocabulary import SPHERE_BASES, SUBDIVISION_SCHEMES

COMMAND = "subdivide"
HELP = "build a subdivided sphere (or subdivide a mesh file) and save it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "base",
        nargs="?",
        metavar="BASE",
        choices=SPHERE_BASES,
        help="sphere base: " + " | ".join(SPHERE_BASES),
    )
    refine = p.add_mutually_exclusive_group()
    refine.add_argument("--level", type=int, help="recursive 1 -> 4 subdivisions (default 0)")
    refine.add_argument("--frequency", type=int, help="segments per base edge")
    p.add_argument("--stacks", type=int, help="uv sphere: bands of latitude (default 16)")
    p.add_argument("--slices", type=int, help="uv sphere: bands of longitude (default 32)")
    p.add_argument("--radius", type=float, help="sphere radius in scene units (default 1)")
    p.add_argument("--mesh", type=Path, metavar="PATH", help="subdivide this mesh file instead")
    p.add_argument("--levels", type=int, help="with --mesh: subdivision levels (default 1)")
    p.add_argument(
        "--scheme",
        choices=SUBDIVISION_SCHEMES,
        help="with --mesh: midpoint (keeps the shape) or loop (smooths); default midpoint",
    )
    p.add_argument(
        "--max-faces",
        type=int,
        default=2**25,
        metavar="N",
        help="refuse to build more faces than this (default 2**25); what the memory cannot "
        "hold is refused anyway",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="output mesh file")
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)


def _reject(args, names: tuple[str, ...], where: str) -> None:
    """A UsageError if any of the flags ``names`` is given: "--level only applies to
    WHERE", "--stacks, --slices only apply to WHERE"."""
    given = [f"--{n.replace('_', '-')}" for n in names if getattr(args, n) is not None]
    if given:
        verb = "only applies" if len(given) == 1 else "only apply"
        raise UsageError(f"subdivide: {', '.join(given)} {verb} to {where}")


def _check_flags(args) -> None:
    """A count below its least (``sphere.MINIMUMS``; --levels 0) or a radius not finite and
    > 0: a usage error naming the flag. (A count too big is refused by the size it makes,
    a runtime error.)"""
    import math

    from meshlight.geometry.sphere import MINIMUMS

    for name, least in {**MINIMUMS, "levels": 0}.items():
        value = getattr(args, name)
        if value is not None and value < least:
            flag = f"--{name.replace('_', '-')}"
            raise UsageError(f"subdivide: {flag} must be an integer >= {least}, got {value}")
    if args.radius is not None and not (math.isfinite(args.radius) and args.radius > 0):
        raise UsageError(
            f"subdivide: --radius must be a finite number > 0 (scene units), got {args.radius:g}"
        )


def _build(args):
    if (args.base is None) == (args.mesh is None):
        raise UsageError("subdivide: give either a sphere BASE or --mesh PATH (exactly one)")
    if args.mesh is not None:  # which flags apply before their ranges: the truer error
        _reject(args, ("level", "frequency", "stacks", "slices", "radius"), "BASE")
    else:
        _reject(args, ("levels", "scheme"), "--mesh (use --level for a sphere)")
        if args.base != "uv":
            _reject(args, ("stacks", "slices"), f"the uv base, not {args.base!r}")
        else:
            _reject(args, ("level", "frequency"), "the polyhedra, not the uv base")
    _check_flags(args)
    if args.mesh is not None:
        from meshlight.geometry.subdivide import subdivide_loop, subdivide_midpoint
        from meshlight.io import load_mesh

        mesh = load_mesh(args.mesh)
        levels = 1 if args.levels is None else args.levels
        if args.scheme == "loop":
            return subdivide_loop(mesh, levels=levels, max_faces=args.max_faces)
        return subdivide_midpoint(mesh, levels=levels, max_faces=args.max_faces)

    from meshlight.geometry.sphere import sphere

    return sphere(
        args.base,
        level=args.level,
        frequency=args.frequency,
        stacks=16 if args.stacks is None else args.stacks,
        slices=32 if args.slices is None else args.slices,
        radius=1.0 if args.radius is None else args.radius,
        max_faces=args.max_faces,
    )


def run(args) -> int:
    from meshlight.geometry.topology import edges
    from meshlight.io import save_mesh
    from meshlight_cli._outputs import mesh_output
    from meshlight_cli._report import emit

    mesh_output(args.output)  # before building: a bad or unwritable output fails at once
    mesh = _build(args)
    save_mesh(mesh, args.output)
    n_edges = len(edges(mesh.faces))
    rows = {
        "mesh": mesh.name,
        "V": mesh.n_vertices,
        "E": n_edges,
        "F": mesh.n_faces,
        "euler_characteristic": mesh.n_vertices - n_edges + mesh.n_faces,
        "output": args.output.resolve(),
    }
    emit(rows, args.json)
    return 0
