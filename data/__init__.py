"""Example scenes (``scenes/``) and studies (``studies/``), installed as ``meshlight.data``,
and the named samples ``meshlight sample`` writes out (the examples plus sample scans).

Sample names are ``scene/NAME`` and ``study/NAME`` for the shipped TOML files and
``mesh/NAME`` for the scans; the bare ``NAME`` works where it is unambiguous (``bunny``,
``fog``; not ``default``, which is a scene and a study). The scans (the Stanford bunny, a
bone) are not copied into meshlight: they come from the sample meshes pymeshlab's wheel
ships, so they need the ``meshlab`` extra.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

from ..errors import MeshlightError, UsageError
from ..extras import require

ROOT = Path(__file__).resolve().parent
#: the scene ``meshlight shade`` renders and a flags-only ``meshlight study`` sweeps
DEFAULT_SCENE = ROOT / "scenes" / "default.toml"


def example_path(relative: str) -> Path:
    """The path of a shipped example file, e.g. ``example_path("scenes/default.toml")``."""
    return ROOT / relative


@dataclass(frozen=True)
class Sample:
    """One named sample: ``kind`` "scene", "study" or "mesh", a one-line ``description``,
    ``credit`` (who made it and on what terms; "" for meshlight's own files) and ``file``
    (the file name inside its folder: scenes/, studies/ or pymeshlab's sample meshes)."""

    name: str
    kind: str
    description: str
    file: str
    credit: str = ""

    @property
    def qualified(self) -> str:
        return f"{self.kind}/{self.name}"


STANFORD = (
    "The Stanford Bunny, from the Stanford 3D Scanning Repository (Stanford University "
    "Computer Graphics Laboratory, https://graphics.stanford.edu/data/3Dscanrep/), as "
    "reconstructed and shipped by pymeshlab (MeshLab, Visual Computing Lab, ISTI-CNR). Free "
    "for research and redistribution with this credit; not for commercial use without the "
    "Laboratory's permission."
)

_MESHES = (
    Sample("bunny", "mesh", "The Stanford bunny, 56,172 faces, watertight", "bunny.obj", STANFORD),
    Sample("bone", "mesh", "A bone scan, 3,022 faces (the simplification study's second scan)",
           "bone.ply", "pymeshlab's sample mesh (MeshLab, Visual Computing Lab, ISTI-CNR)"),
)  # fmt: skip


def _description(path: Path) -> str:
    """The file's leading comment, up to its first colon or full stop."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    for stop in (": ", ". "):
        text = text.split(stop)[0]
    return text.rstrip(".")


def samples() -> list[Sample]:
    """Every sample: the shipped scenes and studies (described by their leading comment),
    then the scans."""
    out = []
    for kind, folder in (("scene", "scenes"), ("study", "studies")):
        for path in sorted((ROOT / folder).glob("*.toml")):
            out.append(Sample(path.stem, kind, _description(path), path.name))
    return out + list(_MESHES)


def find_sample(name: str) -> Sample:
    """The sample called ``name`` (``kind/NAME`` or an unambiguous bare ``NAME``)."""
    every = samples()
    by_qualified = {s.qualified: s for s in every}
    if name in by_qualified:
        return by_qualified[name]
    bare = [s for s in every if s.name == name]
    if len(bare) == 1:
        return bare[0]
    if len(bare) > 1:
        both = " or ".join(s.qualified for s in bare)
        raise UsageError(f"sample {name!r} is ambiguous: say {both}")
    names = sorted(by_qualified) + sorted({s.name for s in every})
    close = difflib.get_close_matches(name, names, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    listed = ", ".join(sorted(by_qualified))
    raise UsageError(f"no sample {name!r}{hint}; `meshlight sample` lists them: {listed}")


def sample_path(name: str) -> Path:
    """The file of the sample ``name`` where it lies (read it, do not write to it). Scans need
    pymeshlab (the ``meshlab`` extra), whose wheel ships them."""
    s = find_sample(name)
    if s.kind == "scene":
        return ROOT / "scenes" / s.file
    if s.kind == "study":
        return ROOT / "studies" / s.file
    return scan_path(s.file)


def scan_path(file: str) -> Path:
    """The path of one of the sample meshes pymeshlab's wheel ships, by its file name
    ("bunny.obj", "bone.ply", "cow.obj", ...): the one place meshlight looks for them. Needs
    pymeshlab (the ``meshlab`` extra)."""
    pymeshlab = require("pymeshlab", f"the sample mesh {file!r}")
    path = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / file
    if not path.is_file():
        raise MeshlightError(
            f"pymeshlab ships no sample mesh {file!r} (looked in {path.parent}); "
            'reinstall it: pip install "meshlight[meshlab]"'
        )
    return path
