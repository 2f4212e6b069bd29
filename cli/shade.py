"""``meshlight shade``: render a scene to an image.

    meshlight shade [SCENE.toml] -o OUT.png|OUT.npy [--shading flat|gouraud|phong]
                    [--size WxH] [--samples S] [--mesh PATH | --sphere BASE[:SPEC]]
                    [--normals WEIGHTING] [--reflection blinn-phong|phong]

Flags override the scene file; without one the default scene (data/scenes/default.toml,
else the built-in defaults) is used. --sphere takes ``icosahedron:3`` (level 3),
``octahedron:f5`` (frequency 5), ``uv:16x32`` (stacks x slices) or a bare base. The output
format follows OUT's extension and is checked before anything is rendered. Prints the output
path and the seconds per stage on stdout.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from meshlight.errors import MeshlightError

COMMAND = "shade"
HELP = "render a scene (TOML) to a PNG or .npy image"

_DEFAULT_SCENE = Path(__file__).resolve().parents[1] / "data" / "scenes" / "default.toml"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", type=Path, metavar="SCENE", help="scene file (TOML)")
    p.add_argument("-o", "--output", type=Path, required=True, help="output image (.png, .npy)")
    p.add_argument("--shading", choices=("flat", "gouraud", "phong"), help="render.shading")
    p.add_argument("--size", metavar="WxH", help="image size in pixels, e.g. 800x600")
    p.add_argument("--samples", type=int, metavar="S", help="S x S samples per pixel")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--mesh", type=Path, metavar="PATH", help="render this mesh file")
    source.add_argument(
        "--sphere",
        metavar="BASE[:SPEC]",
        help="render a sphere: icosahedron:3 (level), octahedron:f5 (frequency), uv:16x32",
    )
    p.add_argument(
        "--normals",
        choices=("uniform", "area", "angle", "max", "file", "exact"),
        help="mesh.normals weighting",
    )
    p.add_argument("--reflection", choices=("blinn-phong", "phong"), help="render.reflection")


def parse_size(text: str) -> tuple[int, int]:
    """ "800x600" -> (800, 600)."""
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise MeshlightError(f"--size: expected WIDTHxHEIGHT such as 800x600, got {text!r}")
    return int(m.group(1)), int(m.group(2))


def parse_sphere(text: str) -> dict:
    """ "icosahedron:3" | "octahedron:f5" | "uv:16x32" | "tetrahedron" -> a mesh.sphere table."""
    base, _, spec = text.partition(":")
    base = base.strip().lower()
    spec = spec.strip().lower()
    if not spec:
        return {"base": base}
    if base == "uv":
        m = re.fullmatch(r"(\d+)x(\d+)", spec)
        if not m:
            raise MeshlightError(
                f"--sphere: a uv sphere takes STACKSxSLICES (uv:16x32), got {text!r}"
            )
        return {"base": base, "stacks": int(m.group(1)), "slices": int(m.group(2))}
    m = re.fullmatch(r"(f?)(\d+)", spec)
    if not m:
        raise MeshlightError(
            "--sphere: expected BASE:LEVEL (icosahedron:3) or BASE:fN (octahedron:f5), "
            f"got {text!r}"
        )
    return {"base": base, ("frequency" if m.group(1) else "level"): int(m.group(2))}


def _overrides(args, scene) -> dict:
    o: dict = {}
    if args.shading:
        o["render.shading"] = args.shading
    if args.reflection:
        o["render.reflection"] = args.reflection
    if args.size:
        o["image.width"], o["image.height"] = parse_size(args.size)
    if args.samples is not None:
        o["image.samples"] = args.samples
    if args.mesh is not None:
        o["mesh.path"] = str(args.mesh)
    if args.sphere:
        table = parse_sphere(args.sphere)
        if scene.mesh.sphere is not None:
            table.setdefault("radius", scene.mesh.sphere.radius)
        o["mesh.sphere"] = table
        if scene.mesh.normals == "file" and not args.normals:
            o["mesh.normals"] = "uniform"
    if args.normals:
        o["mesh.normals"] = args.normals
    return o


def run(args) -> int:
    from meshlight.render.image import image_format
    from meshlight.render.pipeline import render
    from meshlight.scene import Scene

    image_format(args.output)  # unknown extensions and missing folders fail before any work
    folder = args.output.parent
    if not folder.is_dir():
        raise MeshlightError(f"{args.output}: the folder {folder} does not exist; create it first")
    if args.scene is not None:
        scene = Scene.from_toml(args.scene)
    elif _DEFAULT_SCENE.is_file():
        scene = Scene.from_toml(_DEFAULT_SCENE)
    else:
        scene = Scene()
    overrides = _overrides(args, scene)
    if overrides:
        scene = scene.with_overrides(overrides, origin="command line")
    image = render(scene)
    path = image.save(args.output)
    print(path)
    stages = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in image.timings.items())
    print(f"{image.width}x{image.height}: {stages}")
    return 0
