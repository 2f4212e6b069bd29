"""The tessellation study's axes, declared once: ``AXES`` drives the study file's ``[axes]``
table, the row expansion, the convergence series, the recommendation and the CLI's flags.

Each ``Axis`` has

- ``name``: its key in ``[axes]`` and its CLI flag (``--refine-silhouette``);
- ``role``: ``"surface"`` (the smooth surface the rows approximate and measure against:
  rows are only compared within one surface, and it decides which tessellation axes
  apply), ``"tessellation"`` (the mesh built: the base and how fine it is),
  ``"shading"`` (how it is shaded), ``"variant"`` (what is done to the mesh: simplified,
  silhouette refined; the value ``"none"`` leaves the step out), ``"condition"`` (what the
  scene fixes: rows are only compared within one set of conditions). Free axes, any dotted
  scene key such as ``"material.shininess"`` or ``"lights[1].diffuse"``, need no entry and
  count as conditions;
- ``values``: the shape of its values and how a flag's text reads (``Values``);
- ``scene``: the scene keys a value sets (``size`` sets image.width and image.height; the
  surface and the tessellation axes rebuild the mesh's source together, ``mesh.sphere``,
  ``mesh.surface`` or ``mesh.path``; ``ppd`` sets none: it is a condition of the Mach-band
  metric). A value is checked by the scene's own checker at those keys
  (``meshlight.scene.check_value``), so a study accepts exactly what a scene does, with the
  scene's words; the tessellation is checked as one ``mesh.sphere`` / ``mesh.surface``
  table;
- ``default``: the values when a study leaves the axis out (the base scene's own value);
- ``columns``: the row parameters it fills (``uv`` fills stacks and slices);
- for the tessellation's fineness axes, the ``bases`` they refine. Axes whose scene keys
  exclude each other in the scene (``level`` and ``frequency``: ``SphereSpec._EXCLUSIVE``)
  exclude each other here.

The surfaces (``Surfaces``): ``sphere``; ``ellipsoid:A:B:C`` (semi-axes; tessellated from
the sphere's bases); ``torus:R:r`` (major and minor radius; bases ``uv``, the ``uv`` axis's
stacks x slices, and ``lattice``, the distinct slices of the ``uv`` pairs, its rows following
from the shape); ``loop:PATH``: the Loop limit surface of a closed manifold mesh file (the
path relative to the study file), tessellated by ``level`` Loop subdivisions of the file's
mesh (base ``loop``). Each surface sweeps the bases of ``axes.base`` it takes.

A new named axis is one entry in ``AXES`` (plus, for a new shape of value, a ``Values``).
"""

from __future__ import annotations

import copy
import itertools
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import MeshlightError, UsageError
from ..vocabulary import (
    NORMAL_SOURCES,
    POLYHEDRA,
    REFLECTIONS,
    SHADINGS,
    SPHERE_BASES,
    STUDY_SURFACES,
    TORUS_BASES,
)

SURFACE, TESSELLATION, SHADING, VARIANT, CONDITION = (
    "surface", "tessellation", "shading", "variant", "condition"
)  # fmt: skip
ROLES = (SURFACE, TESSELLATION, SHADING, VARIANT, CONDITION)
#: row parameters of free (dotted scene key) axes are named FREE_PREFIX + the key
FREE_PREFIX = "axis:"
NONE = "none"  # the variant value that leaves the mesh step out


def _scene():
    """``meshlight.scene``, imported on first use: the command line builds its flags from
    ``AXES`` and must start fast."""
    import meshlight.scene.editing  # the package and its key editor

    return meshlight.scene


# ---- shapes of values ---------------------------------------------------------------------------
class Values:
    """The shape of an axis's values: ``items`` checks a study file's list and each item's
    shape (the scene checks what the values mean), ``parse`` reads a CLI flag's
    comma-separated text into such a list."""

    def items(self, values: Any, key: str, source: str) -> list:
        if not isinstance(values, list) or not values:
            raise MeshlightError(f"{source}: {key}: must be a non-empty list, got {values!r}")
        return list(values)

    def parse(self, text: str, flag: str) -> list:
        items = [v.strip() for v in text.split(",") if v.strip()]
        if not items:
            raise UsageError(f"--{flag}: give at least one value")
        try:
            values = [self.read(v, flag) for v in items]
        except MeshlightError:  # (a ValueError too) already the words for this item
            raise
        except ValueError:
            raise UsageError(f"--{flag} {text[:80]!r}: expected a comma-separated list") from None
        texts = [repr(v) for v in values]  # (each value makes rows of its own)
        again = next((i for i, t in enumerate(texts) if t in texts[:i]), None)
        if again is not None:
            raise UsageError(
                f"--{flag} {text[:80]!r}: {items[again][:40]!r} repeats a value; give each once"
            )
        return values

    def read(self, item: str, flag: str) -> Any:
        return item


@dataclass(frozen=True)
class Choice(Values):
    """Names from ``meshlight.vocabulary`` (listed in the flag's help). A flag's unknown name
    is a usage error with the nearest name suggested (a study file's, the scene checker's
    error at the axis's key)."""

    choices: tuple[str, ...]

    def read(self, item, flag):
        if item not in self.choices:
            import difflib

            close = difflib.get_close_matches(item, self.choices, n=1, cutoff=0.4)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise UsageError(
                f"--{flag}: {item[:40]!r} is not one of {', '.join(self.choices)}{hint}"
            )
        return item


@dataclass(frozen=True)
class Numbers(Values):
    """Numbers (``integer``: read as ints from the CLI). ``lo``, ``hi``: the range of an
    axis the scene does not check (one without scene keys); None for the others."""

    integer: bool = False
    lo: float | None = None
    hi: float | None = None

    def read(self, item, flag):
        return int(item) if self.integer else float(item)

    def check(self, v: Any, key: str, source: str) -> float:
        """``v`` in [lo, hi], for an axis outside the scene."""
        number = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        if not (number and self.lo <= v <= self.hi):
            raise _scene().CheckError(
                source, key, f"must lie in [{self.lo:g}, {self.hi:g}], got {v!r}"
            )
        return float(v)


@dataclass(frozen=True)
class Optional(Numbers):
    """``"none"`` (leave the mesh step out) or a number."""

    def read(self, item, flag):
        return NONE if item.lower() == NONE else float(item)


@dataclass(frozen=True)
class Pairs(Values):
    """Pairs of integers (UV stacks x slices), written AxB on the CLI."""

    names: tuple[str, str]

    def items(self, values, key, source):
        out = super().items(values, key, source)
        for v in out:
            if not (isinstance(v, list) and len(v) == 2):
                raise MeshlightError(
                    f"{source}: {key}: entries are [{', '.join(self.names)}], got {v!r}"
                )
        return [list(v) for v in out]

    def read(self, item, flag):
        a, sep, b = item.lower().partition("x")
        if not (sep and a.isdigit() and b.isdigit()):
            raise UsageError(
                f"--{flag} {item[:80]!r}: write {' x '.join(self.names)} as e.g. 16x32"
            )
        return [int(a), int(b)]


#: surface kind -> the bases that tessellate it (a Loop surface: its own subdivision levels)
LOOP = "loop"
SURFACE_BASES = {
    "sphere": SPHERE_BASES,
    "ellipsoid": SPHERE_BASES,
    "torus": TORUS_BASES,
    LOOP: (LOOP,),
}
#: the Loop levels a study may sweep (each level has 4 times the faces)
LOOP_LEVELS = (0, 8)
_SURFACE_FORMS = {
    "sphere": "sphere",
    "ellipsoid": "ellipsoid:A:B:C (three semi-axes)",
    "torus": "torus:R:r (major and minor radius)",
    LOOP: "loop:PATH (a closed mesh file)",
}
_SURFACE_NUMBERS = {"sphere": 0, "ellipsoid": 3, "torus": 2}


def surface_kind(value: str) -> str:
    """ "torus" of "torus:1:0.25" (one of vocabulary.STUDY_SURFACES)."""
    return value.partition(":")[0]


def _number_text(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(float(x))


@dataclass(frozen=True)
class Surfaces(Values):
    """Surfaces as text (module docstring): ``sphere``, ``ellipsoid:A:B:C``, ``torus:R:r``,
    ``loop:PATH``; ``check`` gives the canonical text (numbers as written shortest, the path
    absolute) after the scene's checker accepted the shape (``mesh.surface``) and, for
    ``loop:``, the file was read and found closed and manifold."""

    def check(self, value: Any, key: str, source: str, base_dir=None) -> str:
        forms = ", ".join(_SURFACE_FORMS.values())
        if not isinstance(value, str):
            raise MeshlightError(f"{source}: {key}: entries are {forms}; got {value!r}")
        kind, _, rest = value.strip().partition(":")
        kind = kind.strip().lower()
        if kind not in STUDY_SURFACES:
            raise MeshlightError(f"{source}: {key}: {value!r} is not one of {forms}")
        if kind == LOOP:
            return _loop_surface(rest.strip(), key, source, base_dir)
        try:
            numbers = [float(p) for p in rest.split(":")] if rest else []
        except ValueError:
            numbers = None
        if numbers is None or len(numbers) != _SURFACE_NUMBERS[kind]:
            raise MeshlightError(f"{source}: {key}: {value!r}: write {_SURFACE_FORMS[kind]}")
        text = ":".join([kind, *map(_number_text, numbers)])
        table_key, table = surface_table(text)
        if table:
            _scene().check_value(table_key, table, origin=source, label=key)
        return text


def _loop_surface(path_text: str, key: str, source: str, base_dir) -> str:
    """``loop:/absolute/path`` of a control mesh that Loop's limit is defined for."""
    from ..geometry.loop_limit import check_closed_manifold
    from ..io import load_mesh

    if not path_text:
        raise MeshlightError(f"{source}: {key}: 'loop:': write {_SURFACE_FORMS[LOOP]}")
    path = Path(path_text).expanduser()
    if not path.is_absolute():
        path = Path(base_dir or Path.cwd()) / path
    path = Path(os.path.normpath(path.absolute()))
    where = f"{source}: {key}: loop:{path_text}"
    try:
        mesh = load_mesh(path)
    except MeshlightError as e:
        raise MeshlightError(f"{where}: {e}") from None
    check_closed_manifold(mesh.faces, mesh.n_vertices, where)
    return f"{LOOP}:{path}"


def surface_table(value: str) -> tuple[str, Any]:
    """The scene key a canonical surface sets and its shape there: ("mesh.sphere", {}),
    ("mesh.surface", {"kind": "torus", "major": 1.0, "minor": 0.25}), ("mesh.path", PATH)."""
    kind, _, rest = value.partition(":")
    if kind == LOOP:
        return "mesh.path", rest
    numbers = [float(p) for p in rest.split(":")] if rest else []
    if kind == "ellipsoid":
        return "mesh.surface", {"kind": kind, "axes": numbers}
    if kind == "torus":
        return "mesh.surface", {"kind": kind, "major": numbers[0], "minor": numbers[1]}
    return "mesh.sphere", {}


def surface_text(mesh: Any) -> str:
    """The surface of a scene's ``[mesh]`` table as an axis value ("sphere" without
    ``mesh.surface``)."""
    table = mesh.get("surface") if isinstance(mesh, dict) else None
    if not isinstance(table, dict):
        return "sphere"
    if table.get("kind", "torus") == "ellipsoid":
        return ":".join(["ellipsoid", *map(_number_text, table.get("axes", []))])
    return f"torus:{_number_text(table.get('major', 1.0))}:{_number_text(table.get('minor', 0.25))}"


# ---- defaults: what an axis left out sweeps -----------------------------------------------------
Default = Callable[["Axis", dict, str], list]


def _from_scene(axis: Axis, raw: dict, source: str) -> list:
    """The base scene's value at the axis's scene key(s), else the default scene's."""
    values = [scene_value(raw, key) for key in axis.scene]
    if any(v is MISSING for v in values):
        return []
    if isinstance(axis.values, Pairs):
        return [values]
    if len(set(map(repr, values))) > 1:
        keys = " and ".join(axis.scene)
        raise MeshlightError(
            f"{source}: axes.{axis.name}: sets {keys} to one value, but the scene has "
            f"{' and '.join(map(str, values))}; make them equal or give axes.{axis.name}"
        )
    return [values[0]]


def _ppd_default(axis: Axis, raw: dict, source: str) -> list:
    from .sbc import DEFAULT_PPD

    return [DEFAULT_PPD]


def _variant_from_scene(axis: Axis, raw: dict, source: str) -> list:
    """ "none" when the base scene has no such table; else its value (the scene's default
    when the table leaves the key out)."""
    table_key, leaf = axis.scene[0].rpartition(".")[::2]
    table = get_dotted(raw, table_key)
    if not isinstance(table, dict):
        return [NONE]
    value = getattr(
        _scene().check_value(table_key, table, origin=source, label=f"scene.{table_key}"), leaf
    )
    if value is None:
        raise MeshlightError(
            f"{source}: scene.{table_key}: a study sweeps it as a {leaf}; set scene "
            f"{axis.scene[0]} instead of {', '.join(sorted(table))}, or give "
            f"axes.{axis.name} = [{leaf}, ...]"
        )
    return [value]


def _surface_from_scene(axis: Axis, raw: dict, source: str) -> list:
    """The base scene's surface: its ``mesh.surface``, else the sphere."""
    return [surface_text(raw.get("mesh"))]


def _names(choices: tuple[str, ...]) -> str:
    return ",".join(choices)


# ---- the axes -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Axis:
    """One named study axis (see the module docstring)."""

    name: str
    role: str
    values: Values
    scene: tuple[str, ...]
    help: str
    default: Default = _from_scene
    metavar: str | None = None
    columns: tuple[str, ...] = ()
    bases: tuple[str, ...] = ()

    def __post_init__(self):
        if self.role not in ROLES:
            raise ValueError(f"axis {self.name}: role {self.role!r} is not one of {ROLES}")
        if not self.columns:
            object.__setattr__(self, "columns", (self.name,))

    @property
    def flag(self) -> str:
        return self.name.replace("_", "-")

    @property
    def fineness(self) -> bool:
        """A tessellation axis that says how fine the sphere of some bases is."""
        return bool(self.bases)

    @property
    def excludes(self) -> tuple[str, ...]:
        """The axes whose scene keys the scene makes exclusive with this one's."""
        out = []
        sc = _scene()
        for key in self.scene:
            for other in sc.editing.exclusive_siblings(sc.Scene, sc.editing.split_key(key, "axes")):
                out += [a.name for a in AXES if ".".join(map(str, other)) in a.scene]
        return tuple(out)

    def check(self, values: Any, source: str, base_dir=None) -> list:
        """A study file's values for this axis, checked and normalised: their shape here,
        what they mean by the scene's checker at the axis's scene key (the tessellation's
        as whole meshes, in ``check_tessellations``); ``base_dir`` resolves a surface's
        file."""
        key = f"axes.{self.name}"
        values = self.values.items(values, key, source)
        if self.role == SURFACE:
            return [self.values.check(v, key, source, base_dir) for v in values]
        if self.role == TESSELLATION:
            return values
        if not self.scene:
            return [self.values.check(v, key, source) for v in values]
        out = []
        for v in values:
            if v == NONE and self.role == VARIANT:
                out.append(v)
                continue
            for k in self.scene:  # size: the same value for image.width and image.height
                checked = _scene().check_value(k, v, origin=source, label=key)
            out.append(checked)
        return out

    def params(self, value: Any) -> dict[str, Any]:
        """The row parameters of one value ("none" -> None)."""
        if len(self.columns) > 1:
            return dict(zip(self.columns, value, strict=True))
        return {self.columns[0]: None if value == NONE else value}

    def overrides(self, params: dict[str, Any]) -> dict[str, Any]:
        """The dotted scene keys this axis sets for a row's ``params`` (None removes a key:
        a variant's "none" leaves its table out)."""
        value = params[self.columns[0]]
        if self.role == VARIANT and value is None:
            return {self.scene[0].rpartition(".")[0]: None}
        return dict.fromkeys(self.scene, value)


_BASES = (*SPHERE_BASES, *(b for b in TORUS_BASES if b not in SPHERE_BASES))
AXES: tuple[Axis, ...] = (
    Axis("surface", SURFACE, Surfaces(), (), default=_surface_from_scene, metavar="SURFACE",
         help="sphere, ellipsoid:A:B:C, torus:R:r (major, minor) or loop:PATH, e.g. "
              "sphere,torus:1:0.25"),
    Axis("base", TESSELLATION, Choice(_BASES), ("mesh.sphere.base",),
         help=_names(_BASES) + " (each surface takes its own)"),
    Axis("level", TESSELLATION, Numbers(integer=True), ("mesh.sphere.level",),
         help="subdivision levels, e.g. 0,1,2,3", bases=POLYHEDRA),
    Axis("frequency", TESSELLATION, Numbers(integer=True), ("mesh.sphere.frequency",),
         help="edge frequencies instead of levels, e.g. 1,2,4,8", bases=POLYHEDRA),
    Axis("uv", TESSELLATION, Pairs(("stacks", "slices")),
         ("mesh.sphere.stacks", "mesh.sphere.slices"), columns=("stacks", "slices"),
         help="UV stacks x slices, e.g. 8x16,16x32 (a torus lattice takes the slices)",
         bases=("uv",)),
    Axis("normals", SHADING, Choice(NORMAL_SOURCES), ("mesh.normals",),
         help=_names(NORMAL_SOURCES)),
    Axis("refine_silhouette", VARIANT, Optional(), ("mesh.refine_silhouette.max_error_px",),
         default=_variant_from_scene, metavar="PX",
         help="silhouette refinement bounds in pixels, or none, e.g. none,0.5"),
    Axis("simplify", VARIANT, Optional(), ("mesh.simplify.ratio",),
         default=_variant_from_scene, metavar="RATIO",
         help="fractions of faces kept, or none, e.g. none,0.5"),
    Axis("shading", SHADING, Choice(SHADINGS), ("render.shading",), help=_names(SHADINGS)),
    Axis("reflection", CONDITION, Choice(REFLECTIONS), ("render.reflection",),
         help=_names(REFLECTIONS)),
    Axis("size", CONDITION, Numbers(integer=True), ("image.width", "image.height"),
         help="square image sizes in pixels, e.g. 256,512"),
    Axis("ppd", CONDITION, Numbers(lo=1e-3, hi=1e4), (), default=_ppd_default,
         help="pixels per degree of visual angle, e.g. 60"),
)  # fmt: skip
BY_NAME = {a.name: a for a in AXES}


def columns(*roles: str, fineness: bool | None = None) -> tuple[str, ...]:
    """The row parameters of the axes with one of ``roles`` (all when none given), in table
    order; ``fineness`` True / False keeps only the fineness axes / the others."""
    return tuple(
        c
        for a in AXES
        if (not roles or a.role in roles) and (fineness is None or a.fineness == fineness)
        for c in a.columns
    )


# ---- reading [axes] -----------------------------------------------------------------------------
def read_axes(table: Any, scene: dict, source: str, base_dir=None) -> dict[str, list]:
    """The study file's ``[axes]`` table checked and completed: every named axis (its
    values, or its default from the base ``scene`` table), then the free axes in file order.
    ``base_dir``: the folder a ``loop:PATH`` surface is relative to (default: the working
    directory)."""
    if not isinstance(table, dict):
        raise MeshlightError(f"{source}: axes: must be a table, got {table!r}")
    named = {k: v for k, v in table.items() if "." not in k and "[" not in k}
    also = "or a dotted scene key such as 'material.shininess'"
    _scene().check_keys(named, list(BY_NAME), "axes", origin=source, also=also)
    out: dict[str, list] = {}
    if scene.get("objects"):  # no [mesh]: the axes of its keys stay at their defaults
        swept = [a.name for a in AXES if a.name in table and _sets_mesh(a)]
        if swept:
            raise MeshlightError(
                f"{source}: axes.{swept[0]}: the scene's [[objects]] have no [mesh] to set; "
                "sweep one object's key instead, e.g. "
                '"objects.0.mesh.sphere.level" = [1, 2, 3]'
            )
    for axis in AXES:
        given = [x for x in axis.excludes if x in table]
        if axis.name in table and given:
            raise MeshlightError(
                f"{source}: axes.{axis.name}: give it or axes.{given[0]}, not both"
            )
        if axis.name in table:
            values = table[axis.name]
        elif given or any(_in_scene(BY_NAME[x], scene) for x in axis.excludes):
            values = []  # the other one of the pair is swept, or the scene gives it
        else:
            values = axis.default(axis, scene, source)  # checked like given values
        checked = axis.check(values, source, base_dir) if values or axis.name in table else []
        out[axis.name] = checked
    check_tessellations(out, source, given="base" in table)
    free = [k for k in table if k not in BY_NAME]
    base = _scene().Scene.from_dict(scene, source=f"{source} scene") if free else None
    for key in free:
        _refuse_named_key(key, bool(scene.get("objects")), source)
        values = Values().items(table[key], f"axes.{key}", source)
        for v in values:  # the value must fit the base scene (the rows check it again)
            _scene().check_value(scene_key(key), v, base, origin=source, label=f"axes.{key}")
        out[key] = values
    for key, values in out.items():
        texts = [repr(v) for v in values]
        if len(set(texts)) != len(texts):
            raise MeshlightError(f"{source}: axes.{key}: repeats a value: {values}")
    return out


#: the scene keys the surface axis sets (it has none of its own: it makes the mesh source),
#: and whether the keys inside them are its too (a sphere's radius is not)
_SURFACE_KEYS = (("mesh.sphere", False), ("mesh.surface", True), ("mesh.path", True))


def _refuse_named_key(key: str, objects: bool, source: str) -> None:
    """A free axis must not set a key a named axis sets (nor a table holding one, nor a key
    inside one): the free axis, applied last, would override the named axis and the rows
    would say the named axis's value. In a scene of objects the [mesh] axes set nothing."""
    editing = _scene().editing
    parts = editing.split_key(scene_key(key), "axes")
    for a in AXES:
        if objects and _sets_mesh(a):
            continue
        for named, inside in _SURFACE_KEYS if a.role == SURFACE else ((k, True) for k in a.scene):
            other = editing.split_key(named, "axes")
            if parts == other[: len(parts)] or (inside and parts[: len(other)] == other):
                raise MeshlightError(
                    f"{source}: axes.{key}: sets {named}, the {a.name} axis's; sweep "
                    f"axes.{a.name} instead"
                )


def _sets_mesh(axis: Axis) -> bool:
    """Whether the axis sets keys of ``[mesh]`` (the tessellation, normals, variants)."""
    return axis.role in (SURFACE, TESSELLATION) or any(k.startswith("mesh.") for k in axis.scene)


def _in_scene(axis: Axis, scene: dict) -> bool:
    return any(scene_value(scene, k, defaults=False) is not MISSING for k in axis.scene)


def check_tessellations(axes: dict[str, list], source: str, given: bool = True) -> None:
    """Every mesh the surface and tessellation axes sweep, checked by the scene as one
    ``mesh.sphere`` / ``mesh.surface`` table; errors name the axis (``axes.level: must lie
    in [0, 12], got 13``, ``axes.uv: stacks must lie in [2, 4096], got 1``). Every base
    (when ``given``, not the scene's default) must tessellate one of the surfaces, and every
    surface must get a tessellation."""
    tess = _tessellation_axes()
    leaves = _leaves(tess)
    sc = _scene()
    surfaces = axes.get("surface") or ["sphere"]
    kinds = [surface_kind(s) for s in surfaces]
    for base in axes.get("base", []) if given else []:
        if not any(base in SURFACE_BASES[k] for k in kinds):
            takes = "; ".join(f"{s} takes {', '.join(SURFACE_BASES[surface_kind(s)])}"
                              for s in surfaces)  # fmt: skip
            raise sc.CheckError(source, "axes.base", f"{base!r} tessellates none of the "
                                f"surfaces swept ({takes})")  # fmt: skip
    made = {s: 0 for s in surfaces}
    for params in tessellations(axes):
        made[params["surface"]] += 1
        if params["base"] == LOOP:
            lo, hi = LOOP_LEVELS
            level = params["level"]
            if isinstance(level, bool) or not isinstance(level, int) or not lo <= level <= hi:
                raise sc.CheckError(
                    source,
                    "axes.level",
                    f"Loop levels of {params['surface']} must lie in [{lo}, {hi}], got {level!r}",
                )
            continue
        table_key, table = tessellation_table(params)
        try:
            sc.check_value(table_key, table, origin=source, label=table_key)
        except sc.CheckError as e:  # mesh.sphere.stacks: ... -> axes.uv: stacks ...
            leaf = e.key.rpartition(".")[2]
            axis = next((a for a in tess if leaves.get(leaf) in a.columns), None)
            if axis is None:
                raise
            problem = e.problem if len(axis.columns) == 1 else f"{leaf} {e.problem}"
            raise sc.CheckError(source, f"axes.{axis.name}", problem) from None
    for surf, n in made.items():
        if not n:
            needs = (
                "axes.level (its Loop levels)"
                if surface_kind(surf) == LOOP
                else f"axes.base one of {', '.join(SURFACE_BASES[surface_kind(surf)])}"
            )
            raise MeshlightError(f"{source}: axes.surface: {surf} has no tessellation; give "
                                 f"{needs}")  # fmt: skip


def stored_axes(axes: dict[str, list]) -> dict[str, list]:
    """Axes read back from a study folder: axes added to the table since it was written
    take the value that leaves the rows as they were (a variant's "none", the sphere)."""
    missing = {a.name: [NONE] for a in AXES if a.role == VARIANT and a.name not in axes}
    if "surface" not in axes:
        missing["surface"] = ["sphere"]
    return {**missing, **{k: list(v) for k, v in axes.items()}}


# ---- expanding rows -----------------------------------------------------------------------------
def tessellations(axes: dict[str, list]) -> list[dict[str, Any]]:
    """The meshes swept, in order: for each surface, each base of ``axes.base`` that
    tessellates it and every combination of the fineness axes that refine that base
    (``level`` or ``frequency`` for a polyhedron, ``uv`` for a UV grid, the distinct slices
    of ``uv`` for a torus lattice; ``level`` Loop levels for a Loop surface), as row
    parameters (with ``surface`` and ``base``)."""
    out = []
    for surf in axes.get("surface") or ["sphere"]:
        kind = surface_kind(surf)
        if kind == LOOP:
            out += [{"surface": surf, "base": LOOP, "level": lv} for lv in axes.get("level", [])]
            continue
        for base in axes["base"]:
            if base not in SURFACE_BASES[kind]:
                continue
            if base == "lattice":
                slices = dict.fromkeys(pair[1] for pair in axes.get("uv", []))
                out += [{"surface": surf, "base": base, "slices": n} for n in slices]
                continue
            fine = [a for a in AXES if base in a.bases and axes.get(a.name)]
            for combo in itertools.product(*(axes[a.name] for a in fine)):
                params = {"surface": surf, "base": base}
                for a, v in zip(fine, combo, strict=True):
                    params.update(a.params(v))
                out.append(params)
    return out


def _tessellation_axes() -> list[Axis]:
    return [a for a in AXES if a.role == TESSELLATION]


def _leaves(tess: list[Axis]) -> dict[str, str]:
    """Key in the tessellation's table -> row column."""
    pairs = ((key, col) for a in tess for key, col in zip(a.scene, a.columns, strict=True))
    return {key.rpartition(".")[2]: col for key, col in pairs}


def tessellation_table(params: dict[str, Any]) -> tuple[str, Any]:
    """The scene key of a row's mesh source and its value: ``mesh.sphere`` or
    ``mesh.surface`` (the surface's shape and the keys the row's tessellation ``params``
    set, those not None), or ``mesh.path`` (a Loop surface's control mesh)."""
    table_key, shape = surface_table(params.get("surface") or "sphere")
    if table_key == "mesh.path":
        return table_key, shape
    table = dict(shape)
    table.update(
        {
            leaf: params[col]
            for leaf, col in _leaves(_tessellation_axes()).items()
            if params.get(col) is not None
        }
    )
    return table_key, table


def row_scene(scene: dict, params: dict[str, Any], free: list[str], source: str) -> dict:
    """A row's scene table: the base ``scene`` (a copy) with the row's ``params`` set.

    The surface and tessellation axes rebuild the mesh's source (``mesh.sphere`` keeping
    the base scene's other sphere keys, the radius; ``mesh.surface``; ``mesh.path`` for a
    Loop surface), except in a scene of ``[[objects]]`` (no ``[mesh]``: free axes such as
    ``objects.0.mesh.sphere.level`` set its objects' meshes); every other named axis and
    the free axes set their scene keys through
    the scene's key editor (which drops a key the one set excludes, as mesh.simplify.faces
    for a ratio, or mesh.sphere for mesh.surface)."""
    out = copy.deepcopy(scene)
    table_key, source_value = tessellation_table(params)
    old = get_dotted(out, table_key)
    if table_key == "mesh.sphere" and isinstance(old, dict):
        leaves = _leaves(_tessellation_axes())
        source_value.update({k: v for k, v in old.items() if k not in leaves})
    objects = bool(out.get("objects"))  # no [mesh]: its objects' keys are free axes
    sc = _scene()
    for k in free:  # an entry of an array the table leaves to its default (OpenGL's light 0)
        head, *rest = sc.editing.split_key(scene_key(k), "axes")
        if rest and isinstance(rest[0], int) and head not in out:
            out[head] = scene_value(out, head)
    overrides = {} if objects else {table_key: source_value}
    for a in AXES:
        if a.role not in (SURFACE, TESSELLATION) and not (objects and _sets_mesh(a)):
            overrides.update(a.overrides(params))
    overrides.update({scene_key(k): params[f"{FREE_PREFIX}{k}"] for k in free})
    return sc.editing.apply_overrides(out, overrides, sc.Scene, source)


# ---- dotted scene keys --------------------------------------------------------------------------
MISSING = object()
_DEFAULT_SCENE: dict | None = None


def scene_key(key: str) -> str:
    """A free axis's key as the scene's editor writes it: ``lights.1.diffuse`` (a number
    indexing an array of tables) -> ``lights[1].diffuse``."""
    parts = key.split(".")
    out = parts[0]
    for p in parts[1:]:
        out += f"[{p}]" if p.isdigit() else f".{p}"
    return out


def scene_value(raw: dict, key: str, defaults: bool = True) -> Any:
    """The value at dotted ``key`` of a scene table; when it has none (and ``defaults``),
    the default scene's (``Scene()``); MISSING when neither has one."""
    global _DEFAULT_SCENE
    v = get_dotted(raw, key)
    if v is MISSING and defaults:
        if _DEFAULT_SCENE is None:
            _DEFAULT_SCENE = _scene().Scene().to_dict()
        v = get_dotted(_DEFAULT_SCENE, key)
    return v if v is MISSING else copy.deepcopy(v)


def get_dotted(table: dict, key: str) -> Any:
    """The value at a dotted key of a scene table (``lights[0].diffuse``), MISSING when it
    has none."""
    node: Any = table
    for part in _scene().editing.split_key(scene_key(key), "axes"):
        if isinstance(part, int) and isinstance(node, list) and part < len(node):
            node = node[part]
        elif isinstance(part, str) and isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return MISSING
    return node
