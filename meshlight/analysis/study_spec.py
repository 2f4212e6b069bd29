"""The study file (TOML): a base scene plus the axes to sweep, parsed and validated.

A study file, version 1 (every key optional). It is checked by the scene's checker
(``meshlight.scene``): unknown keys, types and ranges are errors in the scene's words,
naming the file and the key (``study.toml: thresholds.sbk: unknown key (did you mean
'sbc'?)``), and every axis value is checked as the scene key it sets (``study.toml:
axes.level: must lie in [0, 12], got 13``)::

    version = 1
    name = "default"
    kind = "render"           # "render" (the real row) | "synthetic" (cheap deterministic rows
                              # for testing the machinery) | "package.module:function"
    scene_file = "scene.toml" # the base scene, relative to this file; [scene] is merged over it
    repeats = 3               # timings are the median of this many renders
    timeout = 300.0           # seconds a row may take before it is recorded as timed out
    images = true             # keep each row's image and band map (for the contact sheet)

    [scene]                   # inline scene tables (scene-format.md), merged over scene_file
    light_model = { ambient = [0.1, 0.1, 0.1] }

    [axes]                    # the sweep: the rows are every combination
    surface = ["sphere", "ellipsoid:1.5:1:0.75", "torus:1:0.25", "loop:cube.obj"]
    base = ["icosahedron", "octahedron", "tetrahedron", "uv"]   # (+ "lattice" for a torus)
    level = [0, 1, 2, 3]      # or frequency = [1, 2, 4, 8] (not both); not used by "uv"
    uv = [[8, 16], [16, 32]]  # [stacks, slices] pairs for base "uv"
    normals = ["uniform", "max"]
    refine_silhouette = ["none", 0.5]   # mesh.refine_silhouette.max_error_px, or "none"
    simplify = ["none", 0.5]  # mesh.simplify.ratio (the fraction of faces kept), or "none"
    shading = ["flat", "gouraud", "phong"]
    reflection = ["blinn-phong"]
    size = [256]              # square image side in pixels
    ppd = [60.0]              # pixels per degree of visual angle (for the Mach-band metric)
    "material.shininess" = [20.0, 80.0]   # any other scene key, dotted: a free axis
    "lights[1].diffuse" = [[0.2, 0.2, 0.2], [0.8, 0.8, 0.8]]   # (or lights.1.diffuse)

    [thresholds]              # for the recommendation ("model no more than a scene needs")
    sbc = 0.005               # spurious band contrast (fraction; 0.005 = 0.5 %)
    silhouette_px = 0.5       # mean silhouette error in pixels
    rms = 1.0                 # RMS shading error in units of 1/255

    [synthetic]               # only with kind = "synthetic" (tests of the runner)
    sleep = 0.05              # seconds per row
    fail_level = 2            # rows at this level raise
    hang_level = 3            # rows at this level sleep past any time limit

The named axes are those of ``axes.AXES``. An axis left out takes the base scene's value
("none" for refine_silhouette and simplify when the scene has no such table; the base
scene's ``mesh.surface`` or the sphere for the surface). A row is identified by a stable
hash of its resolved configuration (kind, the row's scene through the scene parser as
``Scene.identity``: only its keys off their defaults, so a key a later version adds at its
default changes no id; ppd, and a Loop surface's level), so ``--resume`` knows which rows a
folder already holds; repeats, timeout and images change how a row is measured, not what
it is, and are not part of the hash. Rows recorded under other ids (by a version that
hashed otherwise) are taken for the row of the same index and parameters
(``runner.adopt_rows``).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from ..errors import MeshlightError
from ..scene import Checker, build_table
from ..scene.toml import read_toml
from . import axes as ax
from .axes import FREE_PREFIX
from .rows import THRESHOLDS

#: row kind -> the row function that measures it (``package.module:function``; any other
#: kind names its own function)
ROW_FUNCTIONS = {
    "render": "meshlight.analysis.measure:render_row",
    "synthetic": "meshlight.analysis.measure:synthetic_row",
}
BUILTIN_KINDS = tuple(ROW_FUNCTIONS)


# ---- the study file's tables, checked by the scene's checker -----------------------------------
def _check_thresholds(self) -> None:
    c = Checker(self)
    for t in THRESHOLDS:
        c.number(t.key, 0.0, None, lo_open=True)


#: ``[thresholds]``: one field per threshold of rows.THRESHOLDS, a positive number each
Thresholds = dataclasses.make_dataclass(
    "Thresholds",
    [(t.key, float, field(default=t.default)) for t in THRESHOLDS],
    namespace={"_KEY": "thresholds", "__post_init__": _check_thresholds},
    frozen=True,
)


@dataclass(frozen=True)
class Synthetic:
    """``[synthetic]``: how the synthetic rows behave (measure.synthetic_row)."""

    _KEY: ClassVar[str] = "synthetic"
    sleep: float = 0.0
    fail_level: int | None = None
    hang_level: int | None = None

    def __post_init__(self) -> None:
        c = Checker(self)
        c.number("sleep", 0.0, None)
        c.integer("fail_level", optional=True)
        c.integer("hang_level", optional=True)


@dataclass(frozen=True)
class StudyFile:
    """A study file's top-level table, checked (unknown keys, types and ranges, in the
    scene's words); ``scene`` and ``axes`` are checked with the base scene they make."""

    _KEY: ClassVar[str] = ""
    version: int = 1
    name: str = "default"
    kind: str = "render"
    scene_file: str | None = None
    repeats: int = 3
    timeout: float = 300.0
    images: bool = True
    scene: dict = field(default_factory=dict)
    axes: dict = field(default_factory=dict)
    thresholds: Thresholds | None = None
    synthetic: Synthetic | None = None

    def __post_init__(self) -> None:
        c = Checker(self)
        if self.version != 1 or isinstance(self.version, bool):
            raise c.fail("version", f"only version 1 is known, got {self.version!r}")
        c.text("name")
        kind = c.text("kind")
        if kind not in BUILTIN_KINDS and ":" not in kind:
            kinds = " | ".join(f'"{k}"' for k in BUILTIN_KINDS)
            raise c.fail("kind", f"must be {kinds} or 'package.module:function', got {kind!r}")
        c.text("scene_file", optional=True)
        c.integer("repeats", 1)
        c.number("timeout", 0.0, None, lo_open=True)
        c.boolean("images")
        for name in ("scene", "axes"):
            if not isinstance(c.get(name), dict):
                raise c.fail(name, f"must be a table, got {c.get(name)!r}")
        if c.table("thresholds", Thresholds) is None:
            c.set("thresholds", Thresholds())
        if c.table("synthetic", Synthetic) is not None and kind != "synthetic":
            raise c.fail("synthetic", "is only allowed with kind = 'synthetic'")


@dataclass(frozen=True)
class RowTask:
    """One row to compute: ``params`` (the axis values), the row's full ``scene`` table and
    everything a worker needs to measure it (plain data, so it pickles to any process)."""

    id: str
    index: int
    kind: str
    params: dict[str, Any]
    scene: dict[str, Any]
    base_dir: str | None
    repeats: int
    timeout_s: float
    images: bool
    synthetic: dict[str, Any] = field(default_factory=dict)
    source: str = "<study>"
    affinity: str = ""  # the tessellation: rows of one run on one worker where they can

    @property
    def row_fn(self) -> str:
        """The function that measures this row (``package.module:function``)."""
        return ROW_FUNCTIONS.get(self.kind, self.kind)

    def to_dict(self) -> dict[str, Any]:
        return {
            "row_fn": self.row_fn,
            "source": self.source,
            "id": self.id,
            "index": self.index,
            "kind": self.kind,
            "params": self.params,
            "scene": self.scene,
            "base_dir": self.base_dir,
            "repeats": self.repeats,
            "timeout_s": self.timeout_s,
            "images": self.images,
            "synthetic": self.synthetic,
            "affinity": self.affinity,
        }


@dataclass(frozen=True)
class StudySpec:
    """A validated study: the base ``scene`` table, the ``axes`` (normalised lists), and how
    rows are measured. ``source`` names the file (or "flags") for messages."""

    name: str
    kind: str
    scene: dict[str, Any]
    base_dir: str | None
    axes: dict[str, list]
    repeats: int
    timeout_s: float
    images: bool
    thresholds: dict[str, float]
    synthetic: dict[str, Any]
    source: str = "<study>"

    # ---- construction ----------------------------------------------------------------------
    @classmethod
    def from_toml(cls, path: str | Path) -> StudySpec:
        """Read and validate a study file."""
        path = Path(path)
        data = read_toml(path, "study file")
        return cls.from_dict(data, base_dir=path.resolve().parent, source=str(path))

    @classmethod
    def from_dict(
        cls, data: dict[str, Any], base_dir: str | Path | None = None, source: str = "<study>"
    ) -> StudySpec:
        """Validate a study table (the parsed TOML); ``base_dir`` resolves ``scene_file``."""
        f = build_table(StudyFile, data, "", origin=source)
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        scene: dict[str, Any] = {}
        scene_base_dir = str(base)
        if f.scene_file is not None:
            scene_path = (base / f.scene_file).resolve()
            if not scene_path.is_file():
                raise MeshlightError(
                    f"{source}: scene_file: {f.scene_file!r} does not exist (looked for "
                    f"{scene_path})"
                )
            scene = read_toml(scene_path)
            scene_base_dir = str(scene_path.parent)
        scene = _deep_merge(scene, f.scene)
        mesh = scene.get("mesh", {})
        if isinstance(mesh, dict) and "path" in mesh:
            raise MeshlightError(
                f"{source}: scene.mesh.path: not supported in a study: studies sweep "
                "tessellations of a surface against its exact reference; use [mesh] sphere "
                'or surface = {...}, axes.surface = ["loop:PATH"] for a mesh\'s Loop limit '
                "surface, or meshlight study --mesh PATH for simplifications of the mesh"
            )
        spec = cls(
            name=f.name,
            kind=f.kind,
            scene=scene,
            base_dir=scene_base_dir,
            axes=ax.read_axes(f.axes, scene, source, base),
            repeats=f.repeats,
            timeout_s=f.timeout,
            images=f.images,
            thresholds=dataclasses.asdict(f.thresholds),
            synthetic=dict(data.get("synthetic", {})),  # as given: part of the row ids
            source=source,
        )
        spec.rows()  # every row must be valid now, not when a worker meets it
        return spec

    # ---- serialisation (the copy kept in the study folder) ---------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The resolved spec as plain data (JSON-able); ``from_stored`` reads it back."""
        return {
            "version": 1,
            "name": self.name,
            "kind": self.kind,
            "scene": self.scene,
            "base_dir": self.base_dir,
            "axes": self.axes,
            "repeats": self.repeats,
            "timeout": self.timeout_s,
            "images": self.images,
            "thresholds": self.thresholds,
            "synthetic": self.synthetic,
        }

    @classmethod
    def from_stored(cls, data: dict[str, Any], source: str) -> StudySpec:
        """Rebuild a spec from ``to_dict`` output (the study folder's study.json), its
        top-level values checked as a study file's (an edited record is refused as the
        file would be)."""
        if not isinstance(data, dict):
            raise MeshlightError(f"{source}: not a meshlight study record")
        top = ("name", "kind", "repeats", "timeout", "images", "thresholds")
        build_table(StudyFile, {k: data[k] for k in top if k in data}, "", origin=source)
        try:
            return cls(
                name=data["name"],
                kind=data["kind"],
                scene=data["scene"],
                base_dir=data["base_dir"],
                axes=ax.stored_axes(data["axes"]),
                repeats=int(data["repeats"]),
                timeout_s=float(data["timeout"]),
                images=bool(data["images"]),
                thresholds={k: float(v) for k, v in data["thresholds"].items()},
                synthetic=dict(data["synthetic"]),
                source=source,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MeshlightError(f"{source}: not a meshlight study record ({exc})") from None

    # ---- rows --------------------------------------------------------------------------------
    def tessellations(self) -> list[dict[str, Any]]:
        """The meshes swept, in order: row parameters of surface, base + level |
        frequency | stacks, slices."""
        return ax.tessellations(self.axes)

    def free_axes(self) -> list[str]:
        """The dotted scene-key axes, in file order."""
        return [k for k in self.axes if k not in ax.BY_NAME]

    def rows(self) -> list[RowTask]:
        """Every combination of the axes, as row tasks in a stable order: the tessellations,
        then each named axis in table order, then the free axes.

        Made once for the latest spec's content (the thresholds aside: they make no row):
        reading, running and rebuilding a study each ask for them, and every row's scene
        goes through the scene parser (about 1.5 ms a row)."""
        stored = {k: v for k, v in self.to_dict().items() if k != "thresholds"}
        key = json.dumps(stored, sort_keys=True, default=str)
        if key not in _ROWS:
            tasks = self._rows()
            _ROWS.clear()
            _ROWS[key] = tasks
        tasks = _ROWS[key]
        if tasks and tasks[0].source != f"{self.source} row 0":  # the same study read elsewhere
            return [dataclasses.replace(t, source=f"{self.source} row {t.index}") for t in tasks]
        return list(tasks)

    def _rows(self) -> list[RowTask]:
        free = self.free_axes()
        others = [a for a in ax.AXES if a.role not in (ax.SURFACE, ax.TESSELLATION)]
        combos = itertools.product(
            self.tessellations(),
            *[self.axes[a.name] for a in others],
            *[self.axes[k] for k in free],
        )
        tasks = []
        for index, (tess, *values) in enumerate(combos):
            params: dict[str, Any] = dict.fromkeys(ax.columns())
            params.update(tess)
            for a, v in zip(others, values, strict=False):
                params.update(a.params(v))
            params.update(
                {f"{FREE_PREFIX}{k}": v for k, v in zip(free, values[len(others) :], strict=True)}
            )
            scene = ax.row_scene(self.scene, params, free, f"{self.source} row {index}")
            identity = scene
            if self.kind == "render":
                scene, identity = self._resolve(scene, index, params)
            loop = params["base"] == ax.LOOP  # its level is not in the scene
            extra = {"loop_levels": params["level"]} if loop else None
            row_id = row_hash(self.kind, identity, params["ppd"], self.synthetic, extra)
            tasks.append(
                RowTask(
                    id=row_id,
                    index=index,
                    kind=self.kind,
                    params=params,
                    scene=scene,
                    base_dir=self.base_dir,
                    repeats=self.repeats,
                    timeout_s=self.timeout_s,
                    images=self.images,
                    synthetic=self.synthetic,
                    source=f"{self.source} row {index}",
                    affinity=json.dumps(tess, sort_keys=True),
                )
            )
        ids = [t.id for t in tasks]
        if len(set(ids)) != len(ids):
            raise MeshlightError(f"{self.source}: the axes repeat a value; each row must differ")
        return tasks

    def _resolve(self, scene: dict[str, Any], index: int, params: dict[str, Any]):
        """(table, identity): the row's scene through the scene parser, validated (errors
        name the key, the study and the row), with every default filled in, and its
        ``Scene.identity`` (only the keys off their defaults), which the row id hashes:
        equal scenes hash equal, and keys the format gains at their defaults change no id."""
        from ..scene import Scene

        source = f"{self.source} row {index}"
        try:
            parsed = Scene.from_dict(scene, base_dir=self.base_dir, source=source)
        except MeshlightError as exc:
            raise MeshlightError(f"{exc} (row parameters: {_short(params)})") from None
        return parsed.to_dict(), parsed.identity()


#: the latest spec's rows (StudySpec.rows), by the spec's stored content
_ROWS: dict[str, list[RowTask]] = {}


def row_hash(
    kind: str,
    scene: dict[str, Any],
    ppd: float,
    synthetic: dict[str, Any],
    extra: dict[str, Any] | None = None,
) -> str:
    """A stable 16-hex-digit id of a row's resolved configuration (``extra``: what makes the
    row besides its scene, as a Loop surface's level)."""
    config = {"kind": kind, "scene": scene, "ppd": float(ppd), "synthetic": synthetic}
    if extra:
        config["extra"] = extra
    blob = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _short(params: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in params.items() if v is not None)


def _deep_merge(a: dict, b: dict) -> dict:
    out = copy.deepcopy(a)
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out
