"""``meshlight info``: the quality report of a mesh file or a sphere spec, or the objects of
a scene.

    meshlight info MESH [--json] [--sphere-radius R]
    meshlight info SCENE.toml [--json]

MESH is a mesh file (OBJ, PLY, STL, OFF, GLB) or a sphere spec: ``BASE`` (level 0),
``BASE:K`` (K recursive subdivisions), ``BASE:fN`` (frequency N), ``uv:SxL`` (S stacks, L
slices), BASE one of tetrahedron, octahedron, icosahedron (and ``uv`` alone: 16 x 32).
Prints the report as an aligned ``key  value`` table on stdout, or as one JSON object. A
sphere spec knows its sphere; for a file, ``--sphere-radius R`` says it stands for the sphere
of radius R about the origin, which adds the sphere deviation, area deficit and normal errors.
A length or area beyond float64's range (a mesh more than about 1e154 across) shows as inf in
the table and null in the JSON (which has no infinity).

A scene file (``.toml``) lists its objects (``[[objects]]``, or the one of ``[mesh]``), each
built as ``meshlight shade`` builds it: index, name, source, faces, vertices and its bounds
in world coordinates (the model transform applied), then the totals and the whole world's
bounds; ``--json`` gives the same as one object (``objects``: a list).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys

from meshlight.errors import UsageError
from meshlight.vocabulary import SPHERE_BASES

COMMAND = "info"
HELP = (
    "print the quality report of a mesh file or sphere spec, or a scene's objects (table or JSON)"
)

MESH_HELP = (
    "mesh file (.obj .ply .stl .off .glb) or sphere spec: icosahedron:3 (level), "
    "octahedron:f5 (frequency), uv:16x32 (stacks x slices)"
)
SPEC_HELP = MESH_HELP + "; or a scene file (.toml): its objects"


def parse_sphere_spec(text: str) -> dict | None:
    """Keyword arguments of meshlight.sphere for a spec like ``icosahedron:3``, ``octahedron:f5``
    or ``uv:16x32``; None when ``text`` does not start with a sphere base name."""
    base, _, detail = text.partition(":")
    if base not in SPHERE_BASES:
        return None
    spec = None
    if base == "uv":
        match = re.fullmatch(r"(\d+)x(\d+)", detail)
        if not detail:
            spec = {"base": "uv"}
        elif match:
            spec = {"base": "uv", "stacks": count(match[1]), "slices": count(match[2])}
    elif not detail:
        spec = {"base": base, "level": 0}
    elif re.fullmatch(r"\d+", detail):
        spec = {"base": base, "level": count(detail)}
    elif re.fullmatch(r"[fF]\d+", detail):
        spec = {"base": base, "frequency": count(detail[1:])}
    example = "uv:16x32" if base == "uv" else f"{base}:3 or {base}:f5"
    if spec is None:
        raise UsageError(
            f"sphere spec {text[:80]!r}: cannot read {detail[:60]!r}; write e.g. {example}"
        )
    from meshlight.geometry.sphere import MINIMUMS

    low = next(((k, v) for k, v in spec.items() if k != "base" and v < MINIMUMS[k]), None)
    if low is not None:  # (sphere's own error would exit 1, as for a size past a limit)
        raise UsageError(
            f"sphere spec {text[:80]!r}: {low[0]} must be >= {MINIMUMS[low[0]]}, got {low[1]}; "
            f"write e.g. {example}"
        )
    return spec


def count(digits: str) -> int:
    """A count written in decimal digits; too many digits for Python to read (4300) is a
    usage error, not a ValueError (any such count is refused as too large anyway)."""
    if len(digits) > 4000:
        raise UsageError(
            f"a count of {len(digits):,} digits ({digits[:12]}...) is far too large; "
            "ask for fewer faces"
        )
    return int(digits)


def load_mesh_or_sphere(text: str):
    """The Mesh a MESH argument names: a sphere spec (see :func:`parse_sphere_spec`) or a file."""
    spec = parse_sphere_spec(text)
    if spec is not None:
        from meshlight.geometry.sphere import sphere

        return sphere(**spec)
    from meshlight.io import load_mesh

    return load_mesh(text)


def format_table(report: dict) -> str:
    """``key  value`` lines, keys padded to one column; floats to 6 significant digits."""
    width = max(len(k) for k in report)
    lines = []
    for key, value in report.items():
        if value is None:
            shown = "-"
        elif isinstance(value, bool):
            shown = "yes" if value else "no"
        elif isinstance(value, float):
            shown = f"{value:.6g}"
        else:
            shown = str(value)
        lines.append(f"{key:<{width}}  {shown}")
    return "\n".join(lines)


def _as_sphere(mesh, radius: float):
    """``mesh`` with ``surface`` the sphere of ``radius`` about the origin."""
    import math
    from dataclasses import replace

    from meshlight.mesh import Sphere

    if not (math.isfinite(radius) and radius > 0):
        raise UsageError(f"info: --sphere-radius must be a finite number > 0, got {radius}")
    return replace(mesh, surface=Sphere(radius=radius))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", metavar="MESH", help=SPEC_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument(
        "--sphere-radius",
        type=float,
        metavar="R",
        help="the mesh file approximates the sphere of radius R about the origin: also report "
        "the sphere deviation, area deficit and normal errors",
    )


def _source(spec) -> str:
    """A ``[mesh]`` table's source in words: ``sphere icosahedron level 3``, ``box 1 x 2 x 1``."""
    if spec.path is not None:
        return f"file {spec.path.name}"
    if spec.plane is not None:
        w, h = spec.plane.size
        n = spec.plane.subdivisions
        return f"plane {w:g} x {h:g}, {n} x {n} cells"
    if spec.box is not None:
        x, y, z = spec.box.size
        n = spec.box.subdivisions
        return f"box {x:g} x {y:g} x {z:g}, {n} x {n} cells a side"
    if spec.surface is not None:
        return f"surface {spec.surface.kind}"
    sp = spec.sphere
    if sp.base == "uv":
        return f"sphere uv {sp.stacks} x {sp.slices}"
    detail = f"level {sp.level}" if sp.level is not None else f"frequency {sp.frequency}"
    return f"sphere {sp.base} {detail}"


def scene_report(path) -> dict:
    """The objects of the scene file ``path``, built as rendering builds them: a dict with
    ``scene``, ``objects`` (index, name, source, faces, vertices, bounds_min, bounds_max in
    world coordinates), ``faces``, ``vertices`` and the world's ``bounds_min``/``bounds_max``."""
    from meshlight.assembly import build_world
    from meshlight.scene import Scene

    scene = Scene.from_toml(path)
    world = build_world(scene)
    objects = []
    for i, (obj, spec) in enumerate(zip(world.objects, scene.object_specs, strict=True)):
        V = obj.world_mesh.vertices
        objects.append(
            {
                "index": i,
                "name": obj.name,
                "source": _source(spec.mesh),
                "faces": obj.mesh.n_faces,
                "vertices": obj.mesh.n_vertices,
                "bounds_min": V.min(axis=0).tolist(),
                "bounds_max": V.max(axis=0).tolist(),
            }
        )
    V = world.merged.mesh.vertices
    return {
        "scene": str(path),
        "objects": objects,
        "faces": sum(o["faces"] for o in objects),
        "vertices": sum(o["vertices"] for o in objects),
        "bounds_min": V.min(axis=0).tolist(),
        "bounds_max": V.max(axis=0).tolist(),
    }


def format_scene(report: dict) -> str:
    """The objects as aligned columns, then the totals."""

    def vec(v) -> str:
        return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"

    rows = [("#", "name", "source", "faces", "vertices", "bounds (world)")]
    for o in report["objects"]:
        bounds = f"{vec(o['bounds_min'])} .. {vec(o['bounds_max'])}"
        rows.append(
            (str(o["index"]), o["name"], o["source"], str(o["faces"]), str(o["vertices"]), bounds)
        )
    widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
    lines = [f"scene  {report['scene']}"]
    for r in rows:
        cells = [r[0].rjust(widths[0]), *(r[c].ljust(widths[c]) for c in (1, 2))]
        cells += [r[3].rjust(widths[3]), r[4].rjust(widths[4]), r[5]]
        lines.append("  ".join(cells).rstrip())
    total = f"{vec(report['bounds_min'])} .. {vec(report['bounds_max'])}"
    lines.append(
        f"total  {len(report['objects'])} object{'s' * (len(report['objects']) != 1)}, "
        f"{report['faces']} faces, "
        f"{report['vertices']} vertices, bounds {total}"
    )
    return "\n".join(lines)


def run(args) -> int:
    from meshlight.geometry.quality import quality

    if args.mesh.lower().endswith(".toml"):
        if args.sphere_radius is not None:
            raise UsageError("info: --sphere-radius is for a mesh file, not a scene")
        report = scene_report(args.mesh)
        if args.json:
            json.dump(report, sys.stdout, indent=2, allow_nan=False)
            sys.stdout.write("\n")
        else:
            print(format_scene(report))
        return 0
    mesh = load_mesh_or_sphere(args.mesh)
    if args.sphere_radius is not None:
        mesh = _as_sphere(mesh, args.sphere_radius)
    report = quality(mesh)
    if args.json:
        finite = {
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in report.items()
        }
        json.dump(finite, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(format_table(report))
    return 0
