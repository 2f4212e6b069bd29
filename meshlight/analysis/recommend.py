""" "Model no more than a scene needs": the cheapest measured configuration meeting thresholds.

A configuration is what the modeller chooses: shading, base, level / frequency / UV stacks and
slices, and the normals weighting. The conditions are what the scene fixes: the reflection
model, the image size, the pixels per degree and any free scene axis; rows are compared only
within one set of conditions. Cheapest means the lowest measured total render time (the sum of
the per-stage medians: build, normals, rasterize, shade). A configuration meets the thresholds
when all three hold: SBC < ``sbc`` (fraction), mean silhouette error < ``silhouette_px``
pixels, and RMS shading error < ``rms`` (units of 1/255).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .study import METRICS

CONFIG_KEYS = ("shading", "base", "level", "frequency", "stacks", "slices", "normals")
_CONDITION_KEYS = ("reflection", "size", "ppd")
_TESTS = (("sbc", "sbc"), ("silhouette", "silhouette_px"), ("rms", "rms"))


@dataclass(frozen=True)
class Recommendation:
    """For one set of ``conditions``: the ``best`` and ``runner_up`` rows (flat dicts, or None
    when fewer rows meet the thresholds), how many rows were measured and how many met them."""

    conditions: dict[str, Any]
    thresholds: dict[str, float]
    best: dict[str, Any] | None
    runner_up: dict[str, Any] | None
    n_measured: int
    n_meeting: int

    def to_dict(self) -> dict[str, Any]:
        def pick(r):
            return None if r is None else {k: r.get(k) for k in ("id", *CONFIG_KEYS)}

        return {
            "conditions": self.conditions,
            "thresholds": self.thresholds,
            "best": pick(self.best),
            "best_time_total": None if self.best is None else self.best["time_total"],
            "runner_up": pick(self.runner_up),
            "runner_up_time_total": None
            if self.runner_up is None
            else self.runner_up["time_total"],
            "n_measured": self.n_measured,
            "n_meeting": self.n_meeting,
        }

    def describe(self) -> str:
        """Plain words, one paragraph."""
        cond = ", ".join(f"{k} {v}" for k, v in self.conditions.items())
        if self.best is None:
            return (
                f"For {cond}: none of the {self.n_measured} measured configurations meets "
                f"{threshold_words(self.thresholds)}; refine further or relax the thresholds."
            )
        text = (
            f"For {cond}: the cheapest configuration meeting {threshold_words(self.thresholds)} "
            f"is {config_words(self.best)} ({measure_words(self.best)}); "
            f"{self.n_meeting} of {self.n_measured} measured configurations meet them."
        )
        if self.runner_up is not None:
            text += f" Runner-up: {config_words(self.runner_up)} ({measure_words(self.runner_up)})."
        else:
            text += " No other configuration meets them."
        return text


def threshold_words(t: dict[str, float]) -> str:
    return (
        f"SBC < {t['sbc'] * 100:g} %, silhouette error < {t['silhouette_px']:g} px and "
        f"RMS error < {t['rms']:g}/255"
    )


def config_words(row: dict[str, Any]) -> str:
    """'Phong shading, icosahedron level 3, max normals'."""
    if row["base"] == "uv":
        tess = f"UV sphere {row['stacks']} x {row['slices']}"
    elif row.get("level") is not None:
        tess = f"{row['base']} level {row['level']}"
    else:
        tess = f"{row['base']} frequency {row['frequency']}"
    return f"{row['shading'].capitalize()} shading, {tess}, {row['normals']} normals"


def measure_words(row: dict[str, Any]) -> str:
    return (
        f"{row['n_faces']} faces, {row['time_total'] * 1e3:.1f} ms, "
        f"SBC {row[METRICS['sbc']] * 100:.2f} %, silhouette {row[METRICS['silhouette']]:.2f} px, "
        f"RMS {row[METRICS['rms']]:.2f}/255"
    )


def condition_keys(rows: list[dict[str, Any]]) -> list[str]:
    """The condition columns: reflection, size, ppd and any free scene axis."""
    from .convergence import free_keys

    return [*_CONDITION_KEYS, *free_keys(rows)]


def meets(row: dict[str, Any], thresholds: dict[str, float]) -> bool:
    """True when every thresholded metric is measured, finite and below its threshold."""
    for metric, key in _TESTS:
        v = row.get(METRICS[metric])
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v >= thresholds[key]:
            return False
    return True


def recommend(rows: list[dict[str, Any]], thresholds: dict[str, float]) -> list[Recommendation]:
    """One Recommendation per set of conditions, from the successful rows (flat dicts)."""
    ok = [r for r in rows if r["status"] == "ok"]
    keys = condition_keys(ok)
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in ok:
        groups.setdefault(tuple(_hashable(r.get(k)) for k in keys), []).append(r)
    out = []
    for group in groups.values():
        good = sorted((r for r in group if meets(r, thresholds)), key=lambda r: r["time_total"])
        out.append(
            Recommendation(
                conditions={k: group[0].get(k) for k in keys},
                thresholds=dict(thresholds),
                best=good[0] if good else None,
                runner_up=good[1] if len(good) > 1 else None,
                n_measured=len(group),
                n_meeting=len(good),
            )
        )
    return out


def _hashable(v: Any) -> Any:
    return repr(v) if isinstance(v, (list, dict)) else v
