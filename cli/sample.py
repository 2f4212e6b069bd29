"""``meshlight sample``: write one of meshlight's samples to a file, or list them.

    meshlight sample                      # the list: name, kind, description
    meshlight sample NAME -o FILE
    meshlight sample scene/NAME           # a scene's TOML on stdout

NAME is ``scene/NAME``, ``study/NAME`` or ``mesh/NAME`` (or the bare name where it is
unambiguous): the shipped example scenes and studies, and sample scans for the mesh
examples (``bunny``, ``bone``, from the sample meshes pymeshlab ships: they need the
``meshlab`` extra). A mesh is written in the format of FILE's extension (OBJ, PLY, STL, OFF,
GLB), a scene or study as TOML. A study is written with its base scene beside it, as
``<FILE stem>.scene.toml``, and its ``scene_file`` pointing there, so the pair works from any
folder. Prints the path(s) written on stdout and the sample's credit, if it has one, on
stderr. Without ``-o`` a scene (one self-contained TOML text) is printed on stdout instead;
a study (two files) and a mesh (binary) need ``-o``.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from meshlight.errors import MeshlightError, UsageError

COMMAND = "sample"
HELP = "write a sample scene, study or mesh (the Stanford bunny) to a file; no NAME: list them"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "name", nargs="?", metavar="NAME", help="scene/NAME, study/NAME or mesh/NAME (or NAME)"
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        metavar="FILE",
        help="where to write it (without it, a scene is printed on stdout)",
    )


def _list() -> int:
    from meshlight.data import samples

    every = samples()
    width = max(len(s.qualified) for s in every)
    for s in every:
        print(f"{s.qualified:<{width}}  {s.description}")
    return 0


_SCENE_FILE = re.compile(r'^(\s*scene_file\s*=\s*)(["\']).*?\2', re.MULTILINE)


def _write_study(source: Path, output: Path) -> list[Path]:
    """The study as TOML at ``output``, its base scene beside it as ``<stem>.scene.toml``."""
    import tomllib  # here, not at the top: `meshlight --help` imports every command module

    from meshlight.files import atomic_write_text

    text = source.read_text()
    scene_file = tomllib.loads(text).get("scene_file")
    written = []
    if scene_file is not None:
        scene_out = output.with_name(f"{output.stem}.scene.toml")
        atomic_write_text(scene_out, (source.parent / scene_file).resolve().read_text())
        written.append(scene_out)
        text, n = _SCENE_FILE.subn(lambda m: f'{m.group(1)}"{scene_out.name}"', text, count=1)
        if n != 1:  # the shipped studies write scene_file as a plain key = "string" line
            raise MeshlightError(f"sample: cannot point {source.name}'s scene_file at its copy")
    atomic_write_text(output, text)
    return [output, *written]


def _write(sample, output: Path) -> list[Path]:
    from meshlight.data import sample_path
    from meshlight.files import atomic_write_text

    source = sample_path(sample.qualified)
    if sample.kind == "mesh":
        from meshlight.io import load_mesh, save_mesh

        return [save_mesh(load_mesh(source), output)]
    if output.suffix.lower() != ".toml":
        raise UsageError(f"sample: a {sample.kind} is a TOML file; name it *.toml, not {output}")
    if sample.kind == "study":
        return _write_study(source, output)
    return [atomic_write_text(output, source.read_text())]


def run(args) -> int:
    if args.name is None:
        if args.output is not None:
            raise UsageError("sample: -o needs a NAME; `meshlight sample` lists them")
        return _list()
    from meshlight.data import find_sample

    sample = find_sample(args.name)
    if args.output is None:
        if sample.kind != "scene":
            raise UsageError(
                f"sample {args.name}: a {sample.kind} is written to a file: give -o FILE"
                + (" (the study and its scene beside it)" if sample.kind == "study" else "")
            )
        from meshlight.data import sample_path

        sys.stdout.write(sample_path(sample.qualified).read_text())
        return 0
    for path in _write(sample, args.output):
        print(path.resolve())
    if sample.credit:
        print(f"{sample.qualified}: {sample.credit}", file=sys.stderr)
    return 0
