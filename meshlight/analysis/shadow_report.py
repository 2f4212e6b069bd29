"""The shadow study's charts and report: speed against accuracy, the failure modes with their
measured numbers (acne at grazing light, peter-panning at large bias, jagged edges at low
resolution) and the cheapest map that meets ``shadow_study.THRESHOLDS``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..files import atomic_write_bytes, make_folder
from .figures import figure, log_axes, save_png
from .report import appendix
from .shadow_rows import BASE, TASK_KEYS, THRESHOLDS
from .style import MARKERS, color

VALUES = ("acne_pct", "leak_pct", "edge_px", "shadow_ms", "frame_ms", "ray_ms")
FLOOR_PCT = 1e-3  # where a log chart draws 0 %


def _ok(rows) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("status") == "ok"]


def _where(rows, **match) -> list[dict[str, Any]]:
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def _label(r: dict[str, Any]) -> str:
    """The parameters in which a row differs from the base map."""
    diff = [f"{k}={r[k]:g}" if isinstance(r[k], float) else f"{k}={r[k]}" for k in TASK_KEYS
            if r[k] != BASE[k]]  # fmt: skip
    return ", ".join(diff) or "base"


def wrong_pct(r: dict[str, Any]) -> float:
    return r["acne_pct"] + r["leak_pct"]


def meets(r: dict[str, Any]) -> bool:
    return all(r[k] <= v for k, v in THRESHOLDS.items())


def recommend(rows) -> dict[str, Any] | None:
    """The cheapest map meeting the thresholds under the base light and angle: the fewest
    texels, then the fastest shadow stage."""
    fits = [r for r in _where(_ok(rows), light=BASE["light"], angle=BASE["angle"]) if meets(r)]
    return min(fits, key=lambda r: (r["size"], r["shadow_ms"]), default=None)


def make_charts(rows: list[dict[str, Any]], charts_dir: Path) -> dict[str, Path]:
    """Speed against accuracy (wrong pixels and edge error against the shadow stage's time)."""
    ok = _ok(rows)
    if not ok:
        return {}
    make_folder(charts_dir)
    fig = figure(11, 4.4)
    panels = (
        (wrong_pct, "wrongly shadowed + wrongly lit (% of pixels)", FLOOR_PCT),
        (lambda r: r["edge_px"], "shadow edge error (px)", 1e-2),
    )
    lights = sorted({r["light"] for r in ok})
    for j, (value, label, floor) in enumerate(panels):
        ax = fig.add_subplot(1, 2, j + 1)
        for i, kind in enumerate(lights):
            pts = _where(ok, light=kind)
            ax.scatter(
                [max(r["shadow_ms"], 1e-2) for r in pts],
                [max(value(r), floor) for r in pts],
                color=color(kind, lights),
                marker=MARKERS[i % len(MARKERS)],
                s=20,
                label=kind,
            )
            for r in pts:
                ax.annotate(
                    _label(r),
                    (max(r["shadow_ms"], 1e-2), max(value(r), floor)),
                    xytext=(3, 2),
                    textcoords="offset points",
                    fontsize=5,
                    color=color(kind, lights),
                )
        log_axes(ax)
        ax.set_xlabel("shadow maps' render time (ms)")
        ax.set_ylabel(label)
        ax.set_title("shadow maps against shadow rays (truth)", fontsize=9)
        if j == 0:
            ax.legend(fontsize=7, title="light (labels: what differs from the base)",
                      title_fontsize=7)  # fmt: skip
    fig.tight_layout()
    return {"shadow_tradeoff": save_png(fig, charts_dir / "shadow_tradeoff.png")}


def _fmt(v: float) -> str:
    return f"{v:.3g}"


def findings(rows) -> list[str]:
    """The failure modes, each with the rows that show it."""
    ok = _ok(rows)
    out = []
    fixed = {k: BASE[k] for k in ("size", "pcf", "light")}
    none = _where(ok, bias=0.0, slope_bias=0.0, angle=BASE["angle"], **fixed)
    constant = [r for r in _where(ok, slope_bias=0.0, **fixed) if r["bias"] > BASE["bias"]]
    sloped = _where(ok, bias=BASE["bias"], slope_bias=BASE["slope_bias"], **fixed)
    if none and constant and sloped:
        by_bias = {}
        for r in sorted(constant, key=lambda r: (r["bias"], r["angle"])):
            by_bias.setdefault(r["bias"], []).append(f"{_fmt(r['acne_pct'])} % at {r['angle']:g}")
        out.append(
            f"- **Acne at grazing light.** Without any bias {_fmt(none[0]['acne_pct'])} % of the "
            "lit pixels shadow themselves. With a constant bias alone (no slope bias) the acne "
            "left depends on the angle of incidence (too small a bias fails first where the "
            "light grazes the floor): "
            + "; ".join(f"{b:g} units: {', '.join(v)} degrees" for b, v in by_bias.items())
            + f". The slope-scaled bias ({BASE['slope_bias']:g}) follows the angle: "
            + ", ".join(
                f"{_fmt(r['acne_pct'])} % at {r['angle']:g}"
                for r in sorted(sloped, key=lambda r: r["angle"])
            )
            + " degrees with a constant bias of only "
            + f"{BASE['bias']:g} units."
        )
    same = ("size", "slope_bias", "pcf", "light", "angle")
    lifted = []
    for r in sorted(ok, key=lambda r: r["bias"]):
        ref = _where(ok, bias=BASE["bias"], **{k: r[k] for k in same})
        if r["bias"] >= 1e5 and r["slope_bias"] > 0 and ref:
            lifted.append((r, ref[0]))
    if lifted:
        out.append(
            "- **Peter-panning at large bias.** A constant bias lifts the shadow off its "
            "caster: wrongly lit pixels "
            + ", ".join(
                f"{_fmt(r['leak_pct'])} % at {r['bias']:g} units (against {_fmt(ref['leak_pct'])}"
                f" % at {BASE['bias']:g})"
                for r, ref in lifted
            )
            + "."
        )
    fixed = {k: BASE[k] for k in TASK_KEYS if k != "size"}
    sizes = sorted(_where(ok, **fixed), key=lambda r: r["size"])
    if len(sizes) > 1:
        out.append(
            "- **Jagged edges at low resolution.** The shadow edge error falls with the map "
            "size: "
            + ", ".join(f"{_fmt(r['edge_px'])} px at {r['size']}" for r in sizes)
            + "; the maps' render time grows with the texels: "
            + ", ".join(f"{_fmt(r['shadow_ms'])} ms" for r in sizes)
            + "."
        )
    return out


def _table(rows) -> list[str]:
    head = [*TASK_KEYS, *VALUES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if r.get("status") != "ok":
            continue
        cells = [f"{r[k]:g}" if isinstance(r[k], float) else str(r[k]) for k in TASK_KEYS]
        cells += [_fmt(r[k]) for k in VALUES]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def render_report(rows, charts: dict[str, Path], out: Path, missing=()) -> str:
    ok = _ok(rows)
    best = recommend(rows)
    t = THRESHOLDS
    parts = [
        "# Shadow maps against ray-traced shadows",
        "",
        f"{len(ok)} rows measured ({len(missing)} missing). Each row renders the study's scene "
        "(a sphere resting on a floor, 128 x 128, Phong) with the row's shadow maps and with "
        "shadow rays through Embree, the truth; a pixel is shadowed where less than half the "
        "light's diffuse and specular terms reach it. Acne: lit in truth, shadowed by the map; "
        "leaking (peter-panning): shadowed in truth, lit by the map; both in % of the pixels "
        "the light reaches at all. Times are wall-clock on a possibly shared machine.",
        "",
        "## Failure modes",
        "",
        *findings(rows),
        "",
        "## Recommendation",
        "",
    ]
    if best is None:
        parts.append(
            f"No map of the sweep meets acne <= {t['acne_pct']:g} %, leaking <= "
            f"{t['leak_pct']:g} % and edge error <= {t['edge_px']:g} px under the base light."
        )
    else:
        parts.append(
            f"The cheapest map meeting acne <= {t['acne_pct']:g} %, leaking <= "
            f"{t['leak_pct']:g} % and edge error <= {t['edge_px']:g} px "
            f"({BASE['light']} light at {BASE['angle']:g} degrees): **size {best['size']}, "
            f"bias {best['bias']:g}, slope_bias {best['slope_bias']:g}, pcf {best['pcf']}** "
            f"(acne {_fmt(best['acne_pct'])} %, leaking {_fmt(best['leak_pct'])} %, edge "
            f"{_fmt(best['edge_px'])} px, maps {_fmt(best['shadow_ms'])} ms; the shadow rays "
            f"took {_fmt(best['ray_ms'])} ms for the whole frame)."
        )
    parts.append("")
    parts += appendix(out, charts, _table(rows), [])
    return "\n".join(parts)


def write_report(out: Path, spec, rows, missing, charts: dict[str, Path]) -> Path:
    path = out / "report.md"
    atomic_write_bytes(path, render_report(rows, charts, out, missing).encode())
    return path
