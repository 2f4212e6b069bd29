""" "Model no more than a scene needs": the cheapest measured configuration meeting thresholds.

A configuration is what the modeller chooses: shading, base, level / frequency / UV stacks and
slices, the normals weighting, and whether the mesh is simplified or its silhouette refined.
The conditions are what the scene fixes: the reflection model, the image size, the pixels per
degree and any free scene axis; rows are compared only within one set of conditions. Cheapest
means the lowest measured total render time (the sum of the per-stage medians: build (with
simplification and silhouette refinement), normals, rasterize, shade). A configuration meets
the thresholds when all three hold: SBC < ``sbc`` (fraction), mean silhouette error <
``silhouette_px`` pixels, and RMS shading error < ``rms`` (units of 1/255). A simplified or
silhouette-refined row whose mesh came out the same as its plain row's (same vertex and face
counts: the refinement found nothing to split) is that plain configuration, not a
candidate of its own (its time differs only by measurement noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .study import METRICS

CONFIG_KEYS = (
    "shading",
    "base",
    "level",
    "frequency",
    "stacks",
    "slices",
    "normals",
    "simplify",
    "refine_silhouette",
)
_CONDITION_KEYS = ("reflection", "size", "ppd")
_TESTS = (("sbc", "sbc"), ("silhouette", "silhouette_px"), ("rms", "rms"))
#: two times closer than this fraction are a tie (timing noise on a shared machine)
TIMING_TIE = 0.5


@dataclass(frozen=True)
class Recommendation:
    """For one set of ``conditions``: the ``best`` and ``runner_up`` rows (flat dicts, or None
    when fewer rows meet the thresholds), how many rows were measured, how many met them all,
    and how many met each threshold on its own (``n_meeting_each``: "sbc", "silhouette_px",
    "rms" -> count)."""

    conditions: dict[str, Any]
    thresholds: dict[str, float]
    best: dict[str, Any] | None
    runner_up: dict[str, Any] | None
    n_measured: int
    n_meeting: int
    n_meeting_each: dict[str, int]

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
            "n_meeting_each": self.n_meeting_each,
        }

    def describe(self) -> str:
        """Plain words, one paragraph."""
        cond = ", ".join(f"{k} {v}" for k, v in self.conditions.items())
        if self.best is None:
            return (
                f"For {cond}: none of the {self.n_measured} measured configurations meets "
                f"{threshold_words(self.thresholds)} ({self.each_words()}); refine further or "
                "relax the thresholds."
            )
        text = (
            f"For {cond}: the cheapest configuration meeting {threshold_words(self.thresholds)} "
            f"is {config_words(self.best)} ({measure_words(self.best)}); "
            f"{self.n_meeting} of {self.n_measured} measured configurations meet them"
            f" ({self.each_words()})."
        )
        if self.runner_up is None:
            return text + " No other configuration meets them."
        text += f" Runner-up: {config_words(self.runner_up)} ({measure_words(self.runner_up)})."
        best_t, next_t = self.best["time_total"], self.runner_up["time_total"]
        if next_t <= best_t * (1 + TIMING_TIE):
            fewer = min((self.best, self.runner_up), key=lambda r: r["n_faces"])
            text += (
                f" The two times are within {100 * TIMING_TIE:g} % of each other, about the "
                "noise of timings on a shared machine: call it a tie"
                + (
                    f" and prefer the one with fewer faces ({config_words(fewer)})."
                    if fewer is not self.best
                    else "."
                )
            )
        return text

    def each_words(self) -> str:
        """'SBC alone: 2, silhouette alone: 41, RMS alone: 20'."""
        names = {"sbc": "SBC", "silhouette_px": "silhouette", "rms": "RMS"}
        return ", ".join(f"{names[k]} alone: {n}" for k, n in self.n_meeting_each.items())


def threshold_words(t: dict[str, float]) -> str:
    return (
        f"SBC < {t['sbc'] * 100:g} %, silhouette error < {t['silhouette_px']:g} px and "
        f"RMS error < {t['rms']:g}/255"
    )


def config_words(row: dict[str, Any]) -> str:
    """'Phong shading, icosahedron level 2 with the silhouette refined to 0.5 px, max
    normals'."""
    return (
        f"{row['shading'].capitalize()} shading, {tessellation_words(row)}, "
        f"{row['normals']} normals"
    )


def tessellation_words(row: dict[str, Any]) -> str:
    """'icosahedron level 2', 'UV sphere 8 x 16', plus the variant (variant_words)."""
    if row["base"] == "uv":
        tess = f"UV sphere {row['stacks']} x {row['slices']}"
    elif row.get("level") is not None:
        tess = f"{row['base']} level {row['level']}"
    else:
        tess = f"{row['base']} frequency {row['frequency']}"
    variant = variant_words(row)
    return f"{tess} {variant}" if variant else tess


def variant_words(row: dict[str, Any]) -> str:
    """'simplified to 50 % of its faces, with the silhouette refined to 0.5 px', or ''."""
    bits = []
    if row.get("simplify") is not None:
        bits.append(f"simplified to {100 * row['simplify']:g} % of its faces")
    if row.get("refine_silhouette") is not None:
        bits.append(f"with the silhouette refined to {row['refine_silhouette']:g} px")
    return ", ".join(bits)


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


def meets(row: dict[str, Any], thresholds: dict[str, float], only: str | None = None) -> bool:
    """True when every thresholded metric (or just the one of threshold ``only``) is
    measured, finite and below its threshold."""
    for metric, key in _TESTS:
        if only is not None and key != only:
            continue
        v = row.get(METRICS[metric])
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v >= thresholds[key]:
            return False
    return True


def recommend(rows: list[dict[str, Any]], thresholds: dict[str, float]) -> list[Recommendation]:
    """One Recommendation per set of conditions, from the successful rows (flat dicts)."""
    ok = without_void_variants([r for r in rows if r["status"] == "ok"])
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
                n_meeting_each={
                    key: sum(meets(r, thresholds, only=key) for r in group) for _, key in _TESTS
                },
            )
        )
    return out


_VARIANT_KEYS = ("simplify", "refine_silhouette")


def without_void_variants(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows minus the variants that left their plain row's mesh unchanged."""

    def key(r):
        return tuple(
            _hashable(r.get(k))
            for k in (*CONFIG_KEYS, *condition_keys(rows))
            if k not in _VARIANT_KEYS
        )

    plain = {key(r): r for r in rows if all(r.get(k) is None for k in _VARIANT_KEYS)}

    def void(r):
        p = plain.get(key(r))
        return (
            p is not None
            and p is not r
            and (p.get("n_vertices"), p.get("n_faces")) == (r.get("n_vertices"), r.get("n_faces"))
        )

    return [r for r in rows if not void(r)]


def _hashable(v: Any) -> Any:
    return repr(v) if isinstance(v, (list, dict)) else v
