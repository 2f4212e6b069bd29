"""``meshlight refine``: view-dependent silhouette refinement through a scene's camera.

    meshlight refine SCENE.toml [--max-error-px E] -o OUT
    meshlight refine MESH [--original FINE] [--scene SCENE.toml] [--max-error-px E] -o OUT

With a scene, its mesh is prepared exactly as ``meshlight shade`` prepares it (sphere, or the
file simplified if ``mesh.simplify`` asks, the scene's normals) and refined through the
scene's camera and image size; new vertices go onto the sphere, or onto the file's original
mesh when it was simplified, else onto PN triangles. A bare mesh
file uses the camera and image of ``--scene`` (its mesh is ignored), else the default
scene's (eye at (0, 0, 4), framing the unit sphere), and PN triangles unless ``--original``
names the fine mesh it was simplified from. ``--max-error-px`` defaults to the scene's
``mesh.refine_silhouette.max_error_px``, else 0.5.

Before every pass the refined mesh's size is predicted (faces and memory): a bound that would
need more than ``--max-faces`` faces, the memory available or 40 passes is refused at once,
in one line naming ``--max-error-px``; progress goes to stderr.

Prints ``key: value`` lines on stdout: faces and vertices before and after, the bound, the
surface used and the output path (``--json``: one object). The output format follows OUT's
extension.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from meshlight.errors import UsageError

COMMAND = "refine"
HELP = "refine a mesh near its silhouette until the outline is within a pixel bound"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, metavar="SCENE_OR_MESH", help="a scene .toml or a mesh")
    p.add_argument("--max-error-px", type=float, metavar="E", help="outline bound in pixels (0.5)")
    p.add_argument(
        "--original", type=Path, metavar="FINE", help="mesh input: the fine mesh to refine onto"
    )
    p.add_argument(
        "--scene",
        type=Path,
        metavar="SCENE",
        help="mesh input: refine for this scene's camera and image size (default scene's)",
    )
    p.add_argument(
        "--max-faces",
        type=int,
        default=2**24,
        metavar="N",
        help="refuse to grow past N faces (default 2**24) or the memory available, predicted "
        "before each pass",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="output mesh file")
    from meshlight_cli._report import add_json_argument

    add_json_argument(p)


def run(args) -> int:
    from meshlight.assembly import build_mesh, prepare_mesh
    from meshlight.camera import CameraMatrices
    from meshlight.geometry.silhouette import refine_silhouette
    from meshlight.io import save_mesh
    from meshlight.scene import Scene
    from meshlight_cli._outputs import mesh_output
    from meshlight_cli._progress import ProgressBar

    scene_input = args.input.suffix.lower() == ".toml"
    if scene_input:  # which flags apply before their ranges: the truer error
        for flag, value in (("--original", args.original), ("--scene", args.scene)):
            if value is not None:
                raise UsageError(f"refine: {flag} only applies to a mesh input, not a scene")
    if args.max_error_px is not None and not (0 < args.max_error_px < float("inf")):
        raise UsageError(f"refine: --max-error-px must be > 0 pixels, got {args.max_error_px}")
    if args.max_faces < 1:  # (refine_silhouette would call every refinement too big: exit 1)
        raise UsageError(f"refine: --max-faces must be an integer >= 1, got {args.max_faces}")
    mesh_output(args.output)  # before refining: a bad or unwritable output fails at once
    if scene_input:
        scene = Scene.from_toml(args.input)
        if scene.objects:
            raise UsageError(
                f"refine: {args.input} has [[objects]]; refine takes a scene of one [mesh] "
                "(or a mesh file); for objects, set objects[i].mesh.refine_silhouette and "
                "render the scene"
            )
        spec = scene.mesh.refine_silhouette
        bound = spec.max_error_px if spec is not None else 0.5
        if args.max_error_px is not None:
            bound = args.max_error_px
        mesh, original = build_mesh(scene)
        key = "mesh.refine_silhouette.max_error_px"
        with ProgressBar("refine passes") as bar:
            refined = prepare_mesh(
                scene.with_overrides({key: bound}, origin="refine"),
                built=(mesh, original),
                max_faces=args.max_faces,
                progress=bar.update,
            )
    else:
        from meshlight.io import load_mesh

        scene = Scene.from_toml(args.scene) if args.scene is not None else Scene()
        mesh = load_mesh(args.input)
        original = load_mesh(args.original) if args.original is not None else None
        spec = scene.mesh.refine_silhouette if args.scene is not None else None
        bound = spec.max_error_px if spec is not None else 0.5
        if args.max_error_px is not None:
            bound = args.max_error_px
        if mesh.normal_faces is not None:  # file normals with creases: refine the smooth shape
            mesh = mesh.with_normals(None)
        camera = CameraMatrices.from_camera(scene.camera, scene.image.width, scene.image.height)
        with ProgressBar("refine passes") as bar:
            refined = refine_silhouette(
                mesh,
                camera,
                max_error_px=bound,
                surface=original,
                max_faces=args.max_faces,
                progress=bar.update,
            )
    save_mesh(refined, args.output)
    if original is not None:
        surface = f"original mesh ({original.n_faces} faces)"
    elif mesh.surface is not None:
        surface = "sphere"
    else:
        surface = "pn"
    rows = {
        "mesh": mesh.name,
        "faces_before": mesh.n_faces,
        "faces_after": refined.n_faces,
        "vertices_before": mesh.n_vertices,
        "vertices_after": refined.n_vertices,
        "max_error_px": bound,
        "surface": surface,
        "image": f"{scene.image.width}x{scene.image.height}",
        "output": args.output.resolve(),
    }
    from meshlight_cli._report import emit

    emit(rows, args.json)
    return 0
