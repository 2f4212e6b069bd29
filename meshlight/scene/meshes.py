"""``[mesh]``: where the scene's mesh comes from and what is done to it before rendering.

``MeshSpec`` holds exactly one source (``sphere``, a ``SphereSpec``; ``surface``, a
``SurfaceSpec``: an ellipsoid or a torus; ``plane`` or ``box``, the flat primitives of
``PlaneSpec`` / ``BoxSpec``; or ``path``, a file) and the steps applied to it: vertex
normals (``normals``, ``crease_angle``), simplification (``SimplifySpec``) and silhouette
refinement (``RefineSpec``). A new source is one field
here, its table class and its checks, plus its name in ``MeshSpec._EXCLUSIVE`` (setting one
source from the command line or a study drops the others).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from ..shapes import Ellipsoid, Torus
from ..vocabulary import NORMAL_SOURCES, SIMPLIFY_METHODS, SPHERE_BASES, SURFACE_KINDS, TORUS_BASES
from .checker import Checker


@dataclass(frozen=True)
class SphereSpec:
    """``mesh.sphere``: a subdivided polyhedron (``level`` xor ``frequency``) or a UV sphere.

    For a polyhedron base, ``level`` 4-to-1 midpoint subdivisions (default 3 when neither is
    given) or ``frequency`` n cuts per base edge; both are None for "uv", which uses
    ``stacks`` x ``slices`` (ignored otherwise). ``radius`` in scene units.
    """

    _KEY: ClassVar[str] = "mesh.sphere"
    _EXCLUSIVE: ClassVar = (("level", "frequency"),)
    base: str = "icosahedron"
    level: int | None = None
    frequency: int | None = None
    stacks: int = 16
    slices: int = 32
    radius: float = 1.0

    def __post_init__(self) -> None:
        c = Checker(self)
        base = c.choice("base", SPHERE_BASES)
        level = c.integer("level", 0, 12, optional=True)
        frequency = c.integer("frequency", 1, 4096, optional=True)
        c.integer("stacks", 2, 4096)
        c.integer("slices", 3, 8192)
        c.number("radius", 0.0, MAX_SIZE, lo_open=True)
        if base == "uv":
            for name, v in (("level", level), ("frequency", frequency)):
                if v is not None:
                    raise c.fail(name, 'not used with base = "uv" (give stacks and slices)')
        elif level is not None and frequency is not None:
            raise c.fail("frequency", "give level or frequency, not both")
        elif level is None and frequency is None:
            c.set("level", 3)


@dataclass(frozen=True)
class SurfaceSpec:
    """``mesh.surface``: a surface with an exact reference other than the sphere.

    ``kind = "ellipsoid"``: semi-axes ``axes = [a, b, c]`` (> 0), tessellated as the unit
    sphere of ``base`` (default "icosahedron") with ``level`` (default 3) or ``frequency``,
    or ``stacks`` x ``slices`` for "uv", scaled. ``kind = "torus"``: ``major`` and ``minor``
    radius (minor < major unless ``allow_self_intersection``), ``base`` "uv" (``slices``
    around the axis by ``stacks``, default 16, around the tube) or "lattice" (``slices``
    only: the conformal equilateral lattice). Keys of the other kind are refused.
    """

    _KEY: ClassVar[str] = "mesh.surface"
    _EXCLUSIVE: ClassVar = (("level", "frequency"),)
    kind: str = "torus"
    axes: tuple[float, float, float] | None = None
    major: float | None = None
    minor: float | None = None
    allow_self_intersection: bool = False
    base: str | None = None
    level: int | None = None
    frequency: int | None = None
    stacks: int | None = None
    slices: int = 32

    def __post_init__(self) -> None:
        c = Checker(self)
        kind = c.choice("kind", SURFACE_KINDS[1:])
        foreign = {
            "ellipsoid": ("major", "minor"),
            "torus": ("axes", "level", "frequency"),
        }[kind]
        for name in foreign:
            if c.get(name) is not None:
                raise c.fail(name, f'not used with kind = "{kind}"')
        c.boolean("allow_self_intersection")
        c.integer("slices", 3, 8192)
        c.integer("stacks", 2, 4096, optional=True)
        if kind == "ellipsoid":
            if self.axes is None:
                raise c.fail("axes", "an ellipsoid needs its semi-axes, axes = [a, b, c]")
            axes = c.vector("axes", (3,))
            if min(axes) <= 0.0 or max(axes) > MAX_SIZE:
                raise c.fail("axes", f"semi-axes must lie in (0, {MAX_SIZE:g}], got {list(axes)}")
            if self.base is None:
                c.set("base", "icosahedron")
            base = c.choice("base", SPHERE_BASES)
            level = c.integer("level", 0, 12, optional=True)
            frequency = c.integer("frequency", 1, 4096, optional=True)
            if base == "uv":
                for name, v in (("level", level), ("frequency", frequency)):
                    if v is not None:
                        raise c.fail(name, 'not used with base = "uv" (give stacks and slices)')
                if self.stacks is None:
                    c.set("stacks", 16)
            elif level is not None and frequency is not None:
                raise c.fail("frequency", "give level or frequency, not both")
            elif level is None and frequency is None:
                c.set("level", 3)
            return
        for name, default in (("major", 1.0), ("minor", 0.25)):
            if c.get(name) is None:
                c.set(name, default)
            c.number(name, 0.0, MAX_SIZE, lo_open=True)
        if self.minor >= self.major and not self.allow_self_intersection:
            raise c.fail(
                "minor",
                f"minor {self.minor:g} >= major {self.major:g} makes a self-intersecting "
                "torus; give minor < major, or allow_self_intersection = true",
            )
        if self.base is None:
            c.set("base", "uv")
        base = c.choice("base", TORUS_BASES)
        if base == "lattice":
            if self.stacks is not None:
                raise c.fail("stacks", 'not used with base = "lattice" (its rows follow)')
            if self.minor >= self.major:
                raise c.fail("base", '"lattice" needs minor < major; use "uv"')
        elif self.stacks is None:
            c.set("stacks", 16)
        else:
            c.integer("stacks", 3, 4096)

    def record(self):
        """The exact surface (``meshlight.shapes.Ellipsoid`` / ``Torus``), centred at 0."""
        if self.kind == "ellipsoid":
            return Ellipsoid(axes=self.axes)
        return Torus(
            major=self.major, minor=self.minor, allow_self_intersection=self.allow_self_intersection
        )

    def build_arguments(self) -> dict:
        """Keyword arguments of ``meshlight.surface(kind, ...)`` for this table."""
        if self.kind == "ellipsoid":
            out = {"axes": self.axes, "base": self.base}
            if self.base == "uv":
                out.update(stacks=self.stacks, slices=self.slices)
            else:
                out.update(level=self.level, frequency=self.frequency)
            return out
        out = {
            "major": self.major,
            "minor": self.minor,
            "base": self.base,
            "slices": self.slices,
            "allow_self_intersection": self.allow_self_intersection,
        }
        if self.base == "uv":
            out["stacks"] = self.stacks
        return out


@dataclass(frozen=True)
class PlaneSpec:
    """``mesh.plane``: the rectangle ``size`` [w, h] in z = 0 facing +z, centred at the
    origin, cut into ``subdivisions`` x ``subdivisions`` cells of two triangles."""

    _KEY: ClassVar[str] = "mesh.plane"
    size: tuple[float, float] = (2.0, 2.0)
    subdivisions: int = 1

    def __post_init__(self) -> None:
        c = Checker(self)
        size = c.vector("size", (2,))
        if min(size) <= 0.0 or max(size) > MAX_SIZE:
            raise c.fail("size", f"each side must lie in (0, {MAX_SIZE:g}], got {list(size)}")
        c.integer("subdivisions", 1, 1024)


@dataclass(frozen=True)
class BoxSpec:
    """``mesh.box``: the box ``size`` [x, y, z] centred at the origin, each side cut into
    ``subdivisions`` x ``subdivisions`` cells of two triangles, sharp edges."""

    _KEY: ClassVar[str] = "mesh.box"
    size: tuple[float, float, float] = (2.0, 2.0, 2.0)
    subdivisions: int = 1

    def __post_init__(self) -> None:
        c = Checker(self)
        size = c.vector("size", (3,))
        if min(size) <= 0.0 or max(size) > MAX_SIZE:
            raise c.fail("size", f"each side must lie in (0, {MAX_SIZE:g}], got {list(size)}")
        c.integer("subdivisions", 1, 512)


MAX_SIZE = 1e15
"""The largest side of a plane or a box, radius of a sphere or semi-axis or radius of a
surface (scene coordinates stay within float32's range squared, as the camera's and the
lights' do)."""

FLAT_SOURCES = ("plane", "box")
"""The sources made of flat faces: their "exact" normals are the faces' own (per corner on
a box, so its edges stay sharp), the default for them."""


@dataclass(frozen=True)
class SimplifySpec:
    """``mesh.simplify``: reduce to ``faces`` faces or to ``ratio`` of them (exactly one)."""

    _KEY: ClassVar[str] = "mesh.simplify"
    _EXCLUSIVE: ClassVar = (("faces", "ratio"),)
    faces: int | None = None
    ratio: float | None = None
    method: str = "fast"
    preserve_border: bool = False

    def __post_init__(self) -> None:
        c = Checker(self)
        c.integer("faces", 4, 2**31 - 1, optional=True)
        c.number("ratio", 0.0, 1.0, lo_open=True, optional=True)
        if (self.faces is None) == (self.ratio is None):
            raise c.fail("faces", "give exactly one of faces or ratio")
        c.choice("method", SIMPLIFY_METHODS)
        c.boolean("preserve_border")


@dataclass(frozen=True)
class RefineSpec:
    """``mesh.refine_silhouette``: refine until the silhouette is within ``max_error_px``."""

    _KEY: ClassVar[str] = "mesh.refine_silhouette"
    max_error_px: float = 0.5

    def __post_init__(self) -> None:
        Checker(self).number("max_error_px", 0.0, None, lo_open=True)


@dataclass(frozen=True)
class MeshSpec:
    """``[mesh]``: exactly one of ``sphere`` / ``surface`` / ``plane`` / ``box`` / ``path``
    (default: the icosahedron sphere of level 3).

    ``path`` is stored absolute (a relative one resolves against the TOML file's folder, or
    from_dict's base_dir, or the working directory). ``normals`` defaults to "uniform", or
    "exact" (the flat faces' own) for a plane or a box. ``crease_angle`` in degrees.
    Messages name the keys under the table's own path, so the table can sit elsewhere too
    (``objects[1].mesh``).
    """

    _KEY: ClassVar[str] = "mesh"
    _EXCLUSIVE: ClassVar = (("sphere", "surface", "plane", "box", "path"),)  # the sources
    sphere: SphereSpec | None = None
    path: Path | None = None
    surface: SurfaceSpec | None = None
    plane: PlaneSpec | None = None
    box: BoxSpec | None = None
    normals: str | None = None
    crease_angle: float = 180.0
    simplify: SimplifySpec | None = None
    refine_silhouette: RefineSpec | None = None

    SOURCES: ClassVar[tuple[str, ...]] = _EXCLUSIVE[0]

    def __post_init__(self) -> None:
        c = Checker(self)
        for name in ("sphere", "surface", "plane", "box"):
            c.table(name)
        given = [name for name in self.SOURCES if c.get(name) is not None]
        if len(given) > 1:
            first, second = (c.key(n) for n in given[:2])
            raise c.fail(given[1], f"give {first} or {second}, not both")
        if self.path is not None:
            if not isinstance(self.path, str | os.PathLike) or not str(self.path):
                raise c.fail("path", f"must be a file name, got {self.path!r}")
            p = Path(self.path).expanduser()
            if not p.is_absolute():
                p = (c.base_dir or Path.cwd()) / p
            c.set("path", Path(os.path.normpath(p.absolute())))
        elif not given:
            c.set("sphere", SphereSpec())
        flat = self.flat_source
        if self.normals is None:
            c.set("normals", "exact" if flat else "uniform")
        normals = c.choice("normals", NORMAL_SOURCES)
        if normals == "exact" and self.path is not None:
            raise c.fail(
                "normals",
                f'"exact" needs {c.key("sphere")}, {c.key("surface")}, {c.key("plane")} or '
                f"{c.key('box')} (a surface known exactly)",
            )
        if normals == "file" and self.path is None:
            raise c.fail(
                "normals", f'"file" needs {c.key("path")} (a built mesh has no stored normals)'
            )
        c.number("crease_angle", 0.0, 180.0)
        if c.table("simplify") is not None and normals == "file":
            raise c.fail(
                "normals",
                f'"file" cannot be used with {c.key("simplify")} (the simplified mesh\'s '
                'vertices have no stored normals); use "area", "angle", "max" or "uniform"',
            )
        if self.simplify is not None and flat and normals == "exact":
            raise c.fail(
                "normals",
                f'"exact" cannot be used with {c.key("simplify")} on a {flat} (the '
                'simplified faces are not its sides); use "area", "angle", "max" or "uniform"',
            )
        if c.table("refine_silhouette") is not None and flat:
            raise c.fail(
                "refine_silhouette", f"a {flat} is flat: its silhouette has nothing to refine"
            )

    @property
    def flat_source(self) -> str | None:
        """ "plane" or "box" when the source is one of the flat primitives, else None."""
        return next((n for n in FLAT_SOURCES if getattr(self, n) is not None), None)
