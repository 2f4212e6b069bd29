"""Reading study rows: convergence series and orders, tessellation fineness, the Pareto front.

All functions take the flat rows of a study (study.flat_row) and return plain data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .study import NOISE_FLOOR_255
from .study_spec import FREE_PREFIX

FINENESS_KEYS = ("level", "frequency", "stacks", "slices")
SERIES_KEYS = (
    "base",
    "normals",
    "simplify",
    "refine_silhouette",
    "shading",
    "reflection",
    "size",
    "ppd",
)
#: the mesh variants (study_spec.MESH_OPTIONS): None = the plain tessellation
VARIANT_KEYS = ("simplify", "refine_silhouette")


def ok_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["status"] == "ok"]


def is_plain(row: dict[str, Any]) -> bool:
    """Neither simplified nor silhouette-refined: the tessellation as built."""
    return all(row.get(k) is None for k in VARIANT_KEYS)


def plain_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The plain rows; when there are none, the rows of the first variant measured."""
    plain = [r for r in rows if is_plain(r)]
    if plain or not rows:
        return plain
    first = tuple(rows[0].get(k) for k in VARIANT_KEYS)
    return [r for r in rows if tuple(r.get(k) for k in VARIANT_KEYS) == first]


def free_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The free scene-key axes (``axis:material.shininess``) present in the rows."""
    out: list[str] = []
    for r in rows:
        out += [k for k in r if k.startswith(FREE_PREFIX) and k not in out]
    return out


def series(rows: list[dict[str, Any]], keys: tuple[str, ...] = SERIES_KEYS) -> dict[tuple, list]:
    """Successful rows grouped by everything but the tessellation fineness (``keys`` plus the
    free axes), each group sorted by face count. Keys are tuples of (name, value) pairs."""
    names = [*keys, *free_keys(rows)]
    out: dict[tuple, list] = {}
    for r in ok_rows(rows):
        key = tuple((k, _hashable(r.get(k))) for k in names)
        out.setdefault(key, []).append(r)
    for group in out.values():
        group.sort(key=lambda r: r["n_faces"])
    return out


@dataclass(frozen=True)
class Fit:
    """A convergence fit error ~ C h^order: ``order``, ``log_c`` and how many levels it used."""

    order: float
    log_c: float
    n_points: int


def fit_order(h, err, floor: float = NOISE_FLOOR_255) -> Fit | None:
    """Least-squares slope of log(err) against log(h) over the points with err > floor
    (finite, positive h). None when fewer than two points are left."""
    h = np.asarray(h, dtype=np.float64)
    err = np.asarray(err, dtype=np.float64)
    keep = np.isfinite(h) & np.isfinite(err) & (h > 0) & (err > floor)
    if keep.sum() < 2 or np.unique(h[keep]).size < 2:
        return None
    slope, intercept = np.polyfit(np.log(h[keep]), np.log(err[keep]), 1)
    return Fit(float(slope), float(intercept), int(keep.sum()))


def series_order(group: list[dict[str, Any]], metric: str, floor: float = NOISE_FLOOR_255):
    """fit_order of one series' ``metric`` column against its mean edge length."""
    return fit_order(
        [r["edge_mean"] for r in group], [_num(r.get(metric)) for r in group], floor=floor
    )


def fineness(row: dict[str, Any]) -> float:
    """A level-like x value: the level; log2(frequency) for frequency rows (equal to the level
    of the same face count); for UV spheres the icosphere level of equal face count."""
    if row.get("level") is not None:
        return float(row["level"])
    if row.get("frequency") is not None:
        return math.log2(row["frequency"])
    return math.log(row["n_faces"] / 20.0, 4)


def theoretical_silhouette_px(row: dict[str, Any]) -> float:
    """R_px (1 - cos(t / 2)), t = 2 asin(h / 2r) the central angle of a mean-length edge."""
    t = 2.0 * math.asin(min(1.0, row["edge_mean"] / (2.0 * row["radius"])))
    return row["radius_px"] * (1.0 - math.cos(t / 2.0))


def pareto_front(rows: list[dict[str, Any]], x: str, y: str) -> list[dict[str, Any]]:
    """The rows no other row beats in both ``x`` and ``y`` (lower is better), sorted by x."""
    pts = sorted(
        (r for r in rows if math.isfinite(_num(r.get(x))) and math.isfinite(_num(r.get(y)))),
        key=lambda r: (r[x], r[y]),
    )
    front, best = [], math.inf
    for r in pts:
        if r[y] < best:
            front.append(r)
            best = r[y]
    return front


def _num(v: Any) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _hashable(v: Any) -> Any:
    return repr(v) if isinstance(v, (list, dict)) else v
