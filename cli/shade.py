"""``meshlight shade``: render a scene to an image.

    meshlight shade [SCENE.toml] -o OUT.png|OUT.npy [--shading flat|gouraud|phong]
                    [--size WxH] [--samples S] [--mesh PATH | --sphere BASE[:SPEC]]
                    [--normals WEIGHTING] [--reflection blinn-phong|phong] [--fit]
                    [--method raster|raytrace] [--shadows none|map|ray]
                    [--alpha] [--bits 8|16] [--aov depth,normal,face,bands] [--json]

Flags override the scene file; without one the default scene (data/scenes/default.toml,
else the built-in defaults) is used. --sphere takes ``icosahedron:3`` (level 3),
``octahedron:f5`` (frequency 5), ``uv:16x32`` (stacks x slices) or a bare base. A scene of
several objects (``[[objects]]``) renders them all; --mesh and --sphere mean one object (they
replace the scene's objects), --normals sets every object's normals. --fit points the camera
at the mesh's (the objects') bounding sphere (centre of its bounding box) from the scene's
viewing direction, at the distance where it fills the view as the default sphere
does, with near and far scaled alike (``meshlight.assembly.fit_camera``); --mesh without a
scene file implies it (the default camera is made for the unit sphere). The output format
follows OUT's extension and is checked before anything is rendered. --method raytrace draws
with the Whitted ray tracer (shadows, mirrors, glass; it needs Phong shading, which it sets
unless --shading says otherwise). --alpha writes RGBA (the coverage as alpha), --bits 16 a
16-bit PNG, --aov each named output beside OUT as ``OUT-stem.NAME.png|.npy``
(``meshlight_cli._aov_files`` says how each PNG is normalised). Prints the output path and
the seconds per stage on stdout, the camera when it was fitted and the files --aov wrote;
--json prints all of it, with the coverage, as one JSON object instead.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from meshlight.data import DEFAULT_SCENE
from meshlight.errors import MeshlightError, UsageError
from meshlight.vocabulary import (
    NORMAL_SOURCES,
    REFLECTIONS,
    RENDER_METHODS,
    SHADE_OUTPUTS,
    SHADINGS,
    SHADOW_METHODS,
)
from meshlight_cli._report import add_json_argument

COMMAND = "shade"
HELP = "render a scene (TOML) to a PNG or .npy image"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", nargs="?", type=Path, metavar="SCENE", help="scene file (TOML)")
    p.add_argument("-o", "--output", type=Path, required=True, help="output image (.png, .npy)")
    p.add_argument("--shading", choices=SHADINGS, help="render.shading")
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
        choices=NORMAL_SOURCES,
        help="mesh.normals weighting",
    )
    p.add_argument("--reflection", choices=REFLECTIONS, help="render.reflection")
    p.add_argument(
        "--method",
        choices=RENDER_METHODS,
        help="render.method: the rasterizer or the ray tracer (which implies --shading phong)",
    )
    p.add_argument(
        "--shadows",
        choices=SHADOW_METHODS,
        help="render.shadows: shadow maps ([shadow_map] of the scene) or shadow rays",
    )
    p.add_argument(
        "--max-samples",
        type=int,
        default=2**26,
        metavar="N",
        help="refuse images of more than N samples (width x height x samples^2; default "
        "2**26, about 5 GiB); what the memory cannot hold is refused anyway",
    )
    p.add_argument(
        "--fit",
        action="store_true",
        help="aim the camera at the mesh so it fills the view (implied by --mesh without SCENE)",
    )
    out = p.add_argument_group("outputs")
    out.add_argument(
        "--alpha", action="store_true", help="PNG with the coverage as alpha (RGBA, straight)"
    )
    out.add_argument(
        "--bits", type=int, choices=(8, 16), default=8, help="bits a PNG channel (default 8)"
    )
    out.add_argument(
        "--aov",
        metavar="LIST",
        help="also write these beside OUT as OUT-stem.NAME.png|.npy, comma-separated: "
        + ", ".join(SHADE_OUTPUTS)
        + " (bands: sphere and surface scenes)",
    )
    add_json_argument(out)


def parse_size(text: str) -> tuple[int, int]:
    """ "800x600" -> (800, 600)."""
    from meshlight_cli.info import count

    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise UsageError(f"--size: expected WIDTHxHEIGHT such as 800x600, got {text[:80]!r}")
    return count(m.group(1)), count(m.group(2))


def parse_sphere(text: str) -> dict:
    """ "icosahedron:3" | "octahedron:f5" | "uv:16x32" | "tetrahedron" -> a mesh.sphere table."""
    from meshlight_cli.info import count

    base, _, spec = text.partition(":")
    base = base.strip().lower()
    spec = spec.strip().lower()
    if not spec:
        return {"base": base}
    if base == "uv":
        m = re.fullmatch(r"(\d+)x(\d+)", spec)
        if not m:
            raise UsageError(
                f"--sphere: a uv sphere takes STACKSxSLICES (uv:16x32), got {text[:80]!r}"
            )
        return {"base": base, "stacks": count(m.group(1)), "slices": count(m.group(2))}
    m = re.fullmatch(r"(f?)(\d+)", spec)
    if not m:
        raise UsageError(
            "--sphere: expected BASE:LEVEL (icosahedron:3) or BASE:fN (octahedron:f5), "
            f"got {text[:80]!r}"
        )
    return {"base": base, ("frequency" if m.group(1) else "level"): count(m.group(2))}


def _overrides(args, scene) -> dict:
    o: dict = {}
    if args.shading:
        o["render.shading"] = args.shading
    if args.reflection:
        o["render.reflection"] = args.reflection
    if args.method:
        o["render.method"] = args.method
        if args.method == "raytrace" and not args.shading:
            o["render.shading"] = "phong"  # the only shading a ray tracer has
    if args.shadows:
        o["render.shadows"] = args.shadows
    if args.size:
        o["image.width"], o["image.height"] = parse_size(args.size)
    if args.samples is not None:
        o["image.samples"] = args.samples
    if scene.objects and (args.mesh is not None or args.sphere):
        o["objects"] = None  # --mesh and --sphere mean one object: the scene's others go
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
        if scene.objects and "objects" not in o:  # every object's mesh
            o.update(
                {f"objects[{i}].mesh.normals": args.normals for i in range(len(scene.objects))}
            )
        else:
            o["mesh.normals"] = args.normals
    return o


def _bounds_vertices(scene):
    """The vertices to frame before the mesh is prepared (refinement needs the camera)."""
    import numpy as np

    if scene.mesh.sphere is not None or scene.mesh.surface is not None:
        spec = scene.mesh.sphere
        r = spec.radius if spec is not None else scene.mesh.surface.record().bounding_radius
        return np.array([[-r, -r, -r], [r, r, r]]) / np.sqrt(3.0)  # centre 0, radius r
    from meshlight.io import load_mesh

    return load_mesh(scene.mesh.path).vertices


def _fit_target(scene, timings):
    """(what to frame: a mesh or vertices, the prepared mesh or world to render, or None
    when it depends on the camera: refined silhouettes are framed by their unrefined
    meshes)."""
    from meshlight.assembly import build_world, prepare_mesh

    if not scene.objects:
        if scene.mesh.refine_silhouette is None:  # the mesh does not depend on the camera
            mesh = prepare_mesh(scene, timings)
            return mesh, mesh
        return _bounds_vertices(scene), None
    refined = [i for i, o in enumerate(scene.objects) if o.mesh.refine_silhouette is not None]
    plain = scene.with_overrides({f"objects[{i}].mesh.refine_silhouette": None for i in refined})
    world = build_world(plain, {} if refined else timings)
    return world.merged.mesh, None if refined else world


def run(args) -> int:
    from meshlight.assembly import fit_camera, render
    from meshlight.scene import Scene
    from meshlight_cli._outputs import image_output

    image_output(args.output)  # a bad extension or an unwritable path fails before any work
    outputs = _check_outputs(args)
    if args.scene is not None:
        from meshlight.io import MESH_FORMATS

        if args.scene.suffix.lower().lstrip(".") in MESH_FORMATS:
            raise UsageError(
                f"{args.scene}: is a mesh, not a scene file (TOML); render it with --mesh "
                f"{args.scene}"
            )
        scene = Scene.from_toml(args.scene)
    else:  # the default scene, not named in messages: the user gave no scene file
        scene = Scene.from_toml(DEFAULT_SCENE).replace(source=None)
    overrides = _overrides(args, scene)
    if overrides:
        try:
            scene = scene.with_overrides(overrides, origin="command line")
        except MeshlightError as exc:  # a flag's value the scene cannot take
            raise UsageError(str(exc)) from None
    if args.shadows == "none" and scene.render.method == "raytrace":  # (no key says it)
        raise UsageError(
            "--shadows none: the ray tracer always casts shadow rays; drop the flag, or "
            "render with --method raster"
        )
    from meshlight.memory import check_image

    if args.max_samples < 1:  # (check_image would call every image too big: exit 1)
        raise UsageError(f"--max-samples: give a number of samples >= 1, got {args.max_samples}")
    im = scene.image  # the image's size before the mesh is built (--fit builds it first)
    check_image(im.width, im.height, im.samples, args.max_samples)
    fit = args.fit or (args.scene is None and args.mesh is not None)
    mesh, timings = None, {}
    if fit:
        target, mesh = _fit_target(scene, timings)
        scene = fit_camera(scene, target)
    if "bands" in outputs:
        from meshlight.renderer.reference import reference_surface

        try:  # a mesh file has no exact reference: say so before the work
            reference_surface(scene)
        except MeshlightError as exc:
            raise MeshlightError(f"--aov bands: {exc}") from None
    aovs = [n for n in outputs if n != "bands"]
    image = render(scene, mesh, timings, max_samples=args.max_samples, aovs=aovs)
    path = image.save(args.output, alpha=args.alpha, bits=args.bits)
    written, extra = _write_outputs(args.output, outputs, image, scene)
    if args.json:
        from meshlight_cli._report import emit

        emit(_json_report(path, image, scene, fit, written, extra), as_json=True)
        return 0
    print(path)
    stages = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in image.timings.items())
    print(f"{image.width}x{image.height}: {stages}")
    if fit:
        c = scene.camera
        where = f"eye {_vec(c.eye)}, target {_vec(c.target)}"
        print(f"camera: {where}, near {c.near:.4g}, far {c.far:.4g}")
    for name, p in written.items():
        print(f"{name}: {p}")
    return 0


def _check_outputs(args) -> list[str]:
    """The --aov names (checked, each once), and every output path checked before any work."""
    from meshlight_cli._aov_files import aov_path
    from meshlight_cli._outputs import image_output

    npy = args.output.suffix.lower() == ".npy"
    if npy and (args.alpha or args.bits != 8):
        raise UsageError(
            f"{args.output}: --alpha and --bits are PNG options; a .npy image keeps the "
            "float64 colours and the coverage exactly"
        )
    names: list[str] = []
    for name in (args.aov or "").split(","):
        name = name.strip().lower()
        if not name:
            continue
        if name not in SHADE_OUTPUTS:
            raise UsageError(
                f"--aov: unknown output {name!r}; choose from {', '.join(SHADE_OUTPUTS)}"
            )
        if name not in names:
            names.append(name)
    if args.aov is not None and not names:
        raise UsageError(f"--aov: name at least one of {', '.join(SHADE_OUTPUTS)}")
    for name in names:
        image_output(aov_path(args.output, name))
    return names


def _write_outputs(output: Path, names: list[str], image, scene) -> tuple[dict, dict]:
    """Write the --aov outputs beside ``output``: ({name: path}, extra report figures)."""
    from meshlight_cli._aov_files import aov_path, write_aov

    written, extra = {}, {}
    for name in names:
        if name == "bands":
            from meshlight.analysis.metrics import band_map
            from meshlight.renderer.reference import render_reference

            values = band_map(image, render_reference(scene))
            extra["bands_full_scale"] = float(values.max(initial=0.0))
        else:
            values = image.extras[name]
        written[name] = write_aov(name, values, aov_path(output, name))
    return written, extra


def _json_report(path, image, scene, fit: bool, written: dict, extra: dict) -> dict:
    c = scene.camera
    camera = {k: getattr(c, k) for k in ("eye", "target", "up", "fovy", "near", "far")}
    return {
        "output": path,
        "width": image.width,
        "height": image.height,
        "samples": scene.image.samples,
        "timings_s": dict(image.timings),
        "coverage": float(image.mask.mean()),
        "covered_pixels": int((image.mask > 0).sum()),
        "camera": camera,
        "camera_fitted": fit,
        "aovs": written,
        **extra,
    }


def _vec(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
