"""Study rows: the record a worker returns, the tessellation study's columns, and every query
on its rows (the bottom of the analysis floor: everything above reads rows through here).

A row has two forms:

- ``RowRecord``: what a worker returns and ``rows/<id>.json`` stores: ``id``, ``index``, the
  axis ``params``, ``status`` ("ok" | "error" | "timeout"), ``error``, the measured
  ``values`` and where it ran (``wall_s``, ``host``, ``pid``); ``images`` (name -> uint8
  pixels, ``runner.to_8bit``) travel with it to the driver, which writes them as PNG to
  ``images/``.
- a table row, ``RowRecord.flat()``: one flat dict of id, index, status, error, the params,
  the values and the run columns. results.csv / results.json hold these, and the queries
  below, the recommendation, the charts and the report read them.

The tessellation study's columns: the row parameters (``PARAM_KEYS``, from the axes in
``axes.py``, free scene-key axes as ``axis:<key>``), the per-stage times ``time_<stage>``
(``STAGES``) and ``time_total`` in seconds, and the metrics of ``metrics.compare`` (named in
``METRICS``), mesh counts (``n_vertices``, ``n_edges``, ``n_faces``), edge lengths
(``edge_mean``, ``edge_max``) and quality (``q_*``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..vocabulary import SHADINGS
from . import axes as _axes
from .axes import FREE_PREFIX

if TYPE_CHECKING:
    import numpy as np

STAGES = ("build", "normals", "rasterize", "shade")
#: metric name -> column of analysis.metrics.compare's flat dict
METRICS = {
    "rms": "shading_rms",
    "p99": "shading_p99",
    "max": "shading_max",
    "sbc": "sbc_max",
    "silhouette": "silhouette_mean_px",
    "silhouette_max": "silhouette_max_px",
    "highlight": "highlight_value_diff",
    "highlight_position": "highlight_position_px",
}


@dataclass(frozen=True)
class Threshold:
    """A bound of the recommendation ("model no more than a scene needs"): ``key`` in the
    study file's ``[thresholds]`` (and the CLI flag ``--key``), the ``metric`` it bounds,
    its ``default``; for words, the metric's short ``name``, the ``quantity`` bounded, and
    its ``unit`` with the ``scale`` that turns a value into it (the CLI takes that unit)."""

    key: str
    metric: str
    default: float
    name: str
    quantity: str
    description: str
    unit: str
    unit_name: str
    scale: float = 1.0

    def words(self, value: float, fmt: str = "g") -> str:
        """'0.5 %', '0.50 px' (``fmt`` the number format)."""
        return f"{value * self.scale:{fmt}}{self.unit}"


THRESHOLDS = (
    Threshold("sbc", "sbc", 0.005, "SBC", "SBC", "spurious band contrast", " %", "%", 100.0),
    Threshold("silhouette_px", "silhouette", 0.5, "silhouette", "silhouette error",
              "mean silhouette error", " px", "px"),
    Threshold("rms", "rms", 1.0, "RMS", "RMS error", "RMS error", "/255", "1/255"),
)  # fmt: skip
DEFAULT_THRESHOLDS = {t.key: t.default for t in THRESHOLDS}
#: spurious band contrast below this is invisible (metrics.md: 0.5-1 % borderline, above 1 %
#: visible, above 5 % obvious)
SBC_VISIBLE = 0.005
SBC_READINGS = ((SBC_VISIBLE, "invisible"), (0.01, "borderline"), (0.05, "visible"))
#: columns that vary from run to run (excluded when comparing studies)
RUN_COLUMNS = ("wall_s", "host", "pid")
#: the error below which a convergence fit ignores a level (units of 1/255): about 60 float32
#: ulps of a unit value, the rasterizer's float noise
NOISE_FLOOR_255 = 0.002
#: band maps are stored as 8-bit PNG with this relative band contrast at full white (2 %)
BAND_MAP_FULL_SCALE = 0.02

#: the row parameters of the named axes, in table order (free axes follow)
PARAM_KEYS = _axes.columns()
#: the parameters that say how fine a tessellation is (a series runs over these)
FINENESS_KEYS = _axes.columns(fineness=True)
#: the mesh variants (simplified, silhouette refined): None = the plain tessellation
VARIANT_KEYS = _axes.columns(_axes.VARIANT)
#: what the modeller chooses (tessellation, shading, variant): a recommendation's candidates
CONFIG_KEYS = _axes.columns(_axes.SHADING, _axes.TESSELLATION, _axes.VARIANT)
#: what the scene fixes, the surface first (free scene-key axes join them): rows are compared
#: within one set
NAMED_CONDITION_KEYS = _axes.columns(_axes.SURFACE, _axes.CONDITION)
#: a series: rows equal in everything but the fineness (free axes join them)
SERIES_KEYS = tuple(k for k in PARAM_KEYS if k not in FINENESS_KEYS)


# ---- the record -------------------------------------------------------------------------------
@dataclass
class RowRecord:
    """One finished row (see the module docstring); ``ok`` when it was measured."""

    id: str
    index: int
    params: dict[str, Any]
    status: str = "ok"
    error: str = ""
    values: dict[str, Any] = field(default_factory=dict)
    wall_s: float | None = None
    host: str | None = None
    pid: int | None = None
    images: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def failed(cls, id: str, index: int, params: dict[str, Any], status: str, error: str):
        """A row that never returned (its worker died, it passed its time limit)."""
        return cls(id, index, params, status=status, error=error)

    def to_dict(self) -> dict[str, Any]:
        """The stored form (``rows/<id>.json``; images are stored beside it)."""
        return {
            "id": self.id,
            "index": self.index,
            "params": self.params,
            "status": self.status,
            "error": self.error,
            "values": self.values if self.ok else {},
            "wall_s": self.wall_s,
            "host": self.host,
            "pid": self.pid,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> RowRecord:
        """Read ``to_dict`` output back (KeyError / TypeError when it is not a row record)."""
        return cls(
            id=d["id"],
            index=d["index"],
            params=dict(d["params"]),
            status=d["status"],
            error=d["error"],
            values=dict(d["values"]),
            wall_s=d.get("wall_s"),
            host=d.get("host"),
            pid=d.get("pid"),
        )

    def flat(self) -> dict[str, Any]:
        """The table row: id, index, status, error, the params, the values, the run columns."""
        out = {"id": self.id, "index": self.index, "status": self.status, "error": self.error}
        out.update(self.params)
        out.update(self.values if self.ok else {})
        out.update(wall_s=self.wall_s, host=self.host, pid=self.pid)
        return out


def comparable(flat: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Table rows without the columns that vary between runs (timings, host, pid, wall)."""
    return [
        {k: v for k, v in r.items() if not k.startswith("time_") and k not in RUN_COLUMNS}
        for r in flat
    ]


# ---- plain values -----------------------------------------------------------------------------
def finite(v: Any) -> bool:
    """A real number (not a bool, not NaN or infinite): measured."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def positive(v: Any) -> bool:
    return finite(v) and v > 0


def number(v: Any) -> float:
    """``v`` as a float, NaN when it was not measured."""
    return float(v) if finite(v) else math.nan


def hashable(v: Any) -> Any:
    """A column value usable as (part of) a dict key (lists and tables by their text)."""
    return repr(v) if isinstance(v, (list, dict)) else v


def in_order(values: Iterable[Any], order: Iterable[Any] = ()) -> list[Any]:
    """The distinct ``values``: those named in ``order`` (a vocabulary) first, in its order,
    then the others in order of first appearance."""
    seen = list(dict.fromkeys(values))
    known = [v for v in order if v in seen]
    return known + [v for v in seen if v not in known]


# ---- selecting rows ---------------------------------------------------------------------------
def ok_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] == "ok"]


def is_plain(row: dict[str, Any]) -> bool:
    """Neither simplified nor silhouette-refined: the tessellation as built."""
    return all(row.get(k) is None for k in VARIANT_KEYS)


def variant(row: dict[str, Any]) -> tuple:
    """The row's mesh variant (values of VARIANT_KEYS; all None for the plain mesh)."""
    return tuple(row.get(k) for k in VARIANT_KEYS)


def plain_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The plain rows; when there are none, the rows of the first variant measured."""
    plain = [r for r in rows if is_plain(r)]
    if plain or not rows:
        return plain
    first = variant(rows[0])
    return [r for r in rows if variant(r) == first]


def free_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The free scene-key axes (``axis:material.shininess``) present in the rows."""
    out: list[str] = []
    for r in rows:
        out += [k for k in r if k.startswith(FREE_PREFIX) and k not in out]
    return out


def condition_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The condition columns: the named conditions (surface, reflection, size, ppd) and any
    free scene axis; the surface only when a row is not on the sphere (a sphere study reads
    as it did before the surface axis)."""
    sphere_only = all((r.get("surface") or "sphere") == "sphere" for r in rows)
    named = [k for k in NAMED_CONDITION_KEYS if not (sphere_only and k == "surface")]
    return [*named, *free_keys(rows)]


def primary_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The successful rows under the first value of every condition axis (what the charts
    and findings compare, like with like)."""
    ok = ok_rows(rows)
    if not ok:
        return []
    keys = condition_keys(ok)
    first = {k: ok[0].get(k) for k in keys}
    return [r for r in ok if all(r.get(k) == first[k] for k in keys)]


def configuration_keys(rows: list[dict[str, Any]], leave_out=()) -> list[str]:
    """Every parameter of the rows (the configuration, then the conditions) but
    ``leave_out``: rows equal in these differ only in ``leave_out``."""
    return [k for k in (*CONFIG_KEYS, *condition_keys(rows)) if k not in leave_out]


def key_of(row: dict[str, Any], keys: list[str]) -> tuple:
    """The row's values of ``keys``, usable as a dict key."""
    return tuple(hashable(row.get(k)) for k in keys)


def without_void_variants(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows minus the variants that left their plain row's mesh unchanged (same vertex
    and face counts: a refinement that split nothing is the plain configuration)."""
    keys = configuration_keys(rows, VARIANT_KEYS)
    plain = {key_of(r, keys): r for r in rows if is_plain(r)}

    def void(r):
        p = plain.get(key_of(r, keys))
        return (
            p is not None
            and p is not r
            and (p.get("n_vertices"), p.get("n_faces")) == (r.get("n_vertices"), r.get("n_faces"))
        )

    return [r for r in rows if not void(r)]


def series(rows: list[dict[str, Any]], keys: tuple[str, ...] = SERIES_KEYS) -> dict[tuple, list]:
    """Successful rows grouped by everything but the tessellation fineness (``keys`` plus the
    free axes), each group sorted by face count. Keys are tuples of (name, value) pairs."""
    names = [*keys, *free_keys(rows)]
    out: dict[tuple, list] = {}
    for r in ok_rows(rows):
        key = tuple((k, hashable(r.get(k))) for k in names)
        out.setdefault(key, []).append(r)
    for group in out.values():
        group.sort(key=lambda r: r["n_faces"])
    return out


def surfaces_in_order(rows: list[dict[str, Any]]) -> list[str]:
    """The rows' distinct surfaces, in order of first appearance ("sphere" for rows made
    before the surface axis)."""
    return list(dict.fromkeys(r.get("surface") or "sphere" for r in rows))


def on_surface(rows: list[dict[str, Any]], surface: str) -> list[dict[str, Any]]:
    """The rows of one surface."""
    return [r for r in rows if (r.get("surface") or "sphere") == surface]


def fineness(row: dict[str, Any]) -> float:
    """A level-like x value: the level (a Loop surface's Loop level); log2(frequency) for
    frequency rows (equal to the level of the same face count); for UV grids and tori the
    icosphere level of equal face count."""
    if row.get("level") is not None:
        return float(row["level"])
    if row.get("frequency") is not None:
        return math.log2(row["frequency"])
    return math.log(row["n_faces"] / 20.0, 4)


def bases_in_order(rows: list[dict[str, Any]]) -> list[str]:
    """The rows' distinct "base" values, in order of first appearance."""
    return list(dict.fromkeys(r["base"] for r in rows))


def measured_series(rows, metric: str, **match) -> list[dict[str, Any]]:
    """The rows equal to ``match`` (column -> value) where ``metric`` was measured, coarse
    to fine."""
    sel = [
        r for r in rows if all(r.get(k) == v for k, v in match.items()) and finite(r.get(metric))
    ]
    return sorted(sel, key=fineness)


def pareto_front(rows: list[dict[str, Any]], x: str, y: str) -> list[dict[str, Any]]:
    """The rows no other row beats in both ``x`` and ``y`` (lower is better), sorted by x."""
    pts = sorted(
        (r for r in rows if finite(r.get(x)) and finite(r.get(y))),
        key=lambda r: (r[x], r[y]),
    )
    front, best = [], math.inf
    for r in pts:
        if r[y] < best:
            front.append(r)
            best = r[y]
    return front


@dataclass(frozen=True)
class Sheet:
    """The contact sheet's rows: one ``base`` and ``normals`` weighting, its ``shadings``
    (vocabulary order) by its ``levels`` (fineness, coarse to fine); ``cells`` maps
    (shading, level) -> table row (absent where none was measured)."""

    base: str
    normals: str
    shadings: list[str]
    levels: list[float]
    cells: dict[tuple[str, float], dict[str, Any]]


def contact_sheet(rows: list[dict[str, Any]]) -> Sheet | None:
    """The rows a contact sheet shows, of the plain (``plain_rows``) successful ``rows``:
    the icosahedron's if there are any (else the first base's), under the first normals
    weighting; None without rows."""
    rows = plain_rows(ok_rows(rows))
    if not rows:
        return None
    base = "icosahedron" if any(r["base"] == "icosahedron" for r in rows) else rows[0]["base"]
    normals = next(r["normals"] for r in rows if r["base"] == base)
    sel = [r for r in rows if r["base"] == base and r["normals"] == normals]
    return Sheet(
        base=base,
        normals=normals,
        shadings=in_order((r["shading"] for r in sel), SHADINGS),
        levels=sorted({fineness(r) for r in sel}),
        cells={(r["shading"], fineness(r)): r for r in sel},
    )
