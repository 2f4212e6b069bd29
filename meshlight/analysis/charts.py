"""The study charts: matplotlib on the Agg canvas (PNG files, never a window).

- ``convergence.png``: RMS error against face count, log-log, one panel per base, one line
  per shading mode and normals weighting, labelled with its fitted convergence order in h.
- ``sbc.png``: spurious band contrast against level with the 0.5 % visibility line.
- ``pareto.png``: total render time against RMS error, the Pareto front marked (the
  speed-versus-accuracy chart).
- ``silhouette.png``: mean silhouette error against level with the theoretical
  R_px (1 - cos(t/2)) curve.
- ``contact_sheet.png``: rendered images beside their band maps |K * D|.

The conditions charted are the first value of each condition axis (reflection, size, ppd,
free axes) so one chart compares like with like; the tables hold every row.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

from ..io import atomic_write_bytes
from .convergence import (
    fineness,
    ok_rows,
    pareto_front,
    series,
    series_order,
    theoretical_silhouette_px,
)
from .recommend import condition_keys, config_words
from .study import BAND_MAP_FULL_SCALE, METRICS

SBC_VISIBLE = 0.005
_COLORS = {"flat": "tab:red", "gouraud": "tab:blue", "phong": "tab:green"}
_STYLES = ["-", "--", ":", "-."]


def primary_rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The successful rows under the first value of every condition axis."""
    ok = ok_rows(rows)
    if not ok:
        return []
    keys = condition_keys(ok)
    first = {k: ok[0].get(k) for k in keys}
    return [r for r in ok if all(r.get(k) == first[k] for k in keys)]


def make_charts(rows: list[dict[str, Any]], charts_dir: Path, images_dir: Path) -> dict[str, Path]:
    """Draw every chart the rows allow; returns name -> PNG path (charts without data are
    left out)."""
    rows = primary_rows(rows)
    if not rows:
        return {}
    charts_dir.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, draw in (
        ("convergence", _convergence),
        ("sbc", _sbc),
        ("pareto", _pareto),
        ("silhouette", _silhouette),
        ("contact_sheet", lambda fig, r: _contact_sheet(fig, r, images_dir)),
    ):
        fig = _figure()
        if draw(fig, rows):
            path = charts_dir / f"{name}.png"
            _save(fig, path)
            out[name] = path
    return out


def _figure():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    atomic_write_bytes(path, buf.getvalue())


def _bases(rows) -> list[str]:
    out: list[str] = []
    for r in rows:
        if r["base"] not in out:
            out.append(r["base"])
    return out


def _panels(fig, rows):
    bases = _bases(rows)
    axes = fig.subplots(1, len(bases), squeeze=False)[0]
    return list(zip(bases, axes, strict=True))


def _lines(rows, base):
    """(label stem, colour, style, group) per series of one base."""
    groups = [g for g in series(rows).values() if g[0]["base"] == base]
    normals = sorted({g[0]["normals"] for g in groups})
    for g in groups:
        r = g[0]
        style = _STYLES[normals.index(r["normals"]) % len(_STYLES)]
        yield f"{r['shading']}, {r['normals']}", _COLORS[r["shading"]], style, g


def _convergence(fig, rows) -> bool:
    metric = METRICS["rms"]
    drew = False
    for base, ax in _panels(fig, rows):
        for stem, color, style, g in _lines(rows, base):
            pts = [(r["n_faces"], r[metric]) for r in g if _pos(r.get(metric))]
            if len(pts) < 2:
                continue
            fit = series_order(g, metric)
            order = "n/a" if fit is None else f"{fit.order:.2f}"
            ax.loglog(
                *zip(*pts, strict=True),
                style,
                marker="o",
                color=color,
                label=f"{stem}: order {order}",
            )
            drew = True
        ax.set_title(base)
        ax.set_xlabel("faces")
        ax.set_ylabel("RMS error (1/255)")
        ax.grid(True, which="both", alpha=0.3)
        _legend(ax)
    fig.suptitle("Shading error against face count (order: slope of log error vs log h)")
    fig.tight_layout()
    return drew


def _sbc(fig, rows) -> bool:
    metric = METRICS["sbc"]
    drew = False
    for base, ax in _panels(fig, rows):
        for stem, color, style, g in _lines(rows, base):
            pts = [(fineness(r), 100 * r[metric]) for r in g if _pos(r.get(metric))]
            if pts:
                ax.semilogy(*zip(*pts, strict=True), style, marker="o", color=color, label=stem)
                drew = True
        ax.axhline(100 * SBC_VISIBLE, color="k", lw=1, label="0.5 % visibility")
        ax.set_title(base)
        ax.set_xlabel("level" if base != "uv" else "icosphere level of equal faces")
        ax.set_ylabel("spurious band contrast (%)")
        ax.grid(True, which="both", alpha=0.3)
        _legend(ax)
    fig.suptitle("Mach bands: spurious band contrast against level")
    fig.tight_layout()
    return drew


def _pareto(fig, rows) -> bool:
    metric = METRICS["rms"]
    pts = [r for r in rows if _pos(r.get(metric)) and _pos(r.get("time_total"))]
    if not pts:
        return False
    ax = fig.subplots()
    for shading, color in _COLORS.items():
        sel = [r for r in pts if r["shading"] == shading]
        if sel:
            ax.scatter(
                [1e3 * r["time_total"] for r in sel],
                [r[metric] for r in sel],
                color=color,
                alpha=0.6,
                label=shading,
            )
    front = pareto_front(pts, "time_total", metric)
    ax.plot(
        [1e3 * r["time_total"] for r in front],
        [r[metric] for r in front],
        "k-",
        drawstyle="steps-post",
        lw=1,
        label="Pareto front",
    )
    ax.scatter(
        [1e3 * r["time_total"] for r in front],
        [r[metric] for r in front],
        facecolors="none",
        edgecolors="k",
        s=90,
    )
    for r in front:
        ax.annotate(
            config_words(r).replace(" shading", ""),
            (1e3 * r["time_total"], r[metric]),
            fontsize=6,
            xytext=(4, 4),
            textcoords="offset points",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("total render time (ms, median of repeats)")
    ax.set_ylabel("RMS error (1/255)")
    ax.set_title("Speed against accuracy")
    ax.grid(True, which="both", alpha=0.3)
    _legend(ax)
    fig.tight_layout()
    return True


def _silhouette(fig, rows) -> bool:
    metric = METRICS["silhouette"]
    drew = False
    for base, ax in _panels(fig, rows):
        theory = {}
        for stem, color, style, g in _lines(rows, base):
            pts = [(fineness(r), r[metric]) for r in g if _pos(r.get(metric))]
            if pts:
                ax.semilogy(*zip(*pts, strict=True), style, marker="o", color=color, label=stem)
                drew = True
            for r in g:
                theory[fineness(r)] = theoretical_silhouette_px(r)
        if theory:
            xs = sorted(theory)
            ax.semilogy(
                xs,
                [theory[x] for x in xs],
                "k--",
                lw=1.5,
                label="R (1 - cos(t/2)), t = mean edge's angle",
            )
        ax.set_title(base)
        ax.set_xlabel("level" if base != "uv" else "icosphere level of equal faces")
        ax.set_ylabel("mean silhouette error (px)")
        ax.grid(True, which="both", alpha=0.3)
        _legend(ax)
    fig.suptitle("The polygonal silhouette: no shading mode changes it")
    fig.tight_layout()
    return drew


def _contact_sheet(fig, rows, images_dir: Path) -> bool:
    from PIL import Image as PILImage

    base = "icosahedron" if any(r["base"] == "icosahedron" for r in rows) else rows[0]["base"]
    normals = rows[0]["normals"]
    sel = [r for r in rows if r["base"] == base and r["normals"] == normals]
    shadings = [s for s in _COLORS if any(r["shading"] == s for r in sel)]
    levels = sorted({fineness(r) for r in sel})
    if len(levels) > 5:
        levels = [levels[round(i * (len(levels) - 1) / 4)] for i in range(5)]
    cells = {(r["shading"], fineness(r)): r for r in sel}
    if not any((images_dir / f"{r['id']}.png").exists() for r in sel):
        return False
    fig.set_size_inches(2.2 * 2 * len(levels), 2.4 * len(shadings))
    axes = fig.subplots(len(shadings), 2 * len(levels), squeeze=False)
    for i, shading in enumerate(shadings):
        for j, level in enumerate(levels):
            r = cells.get((shading, level))
            for k, suffix in enumerate(("", "-bands")):
                ax = axes[i][2 * j + k]
                ax.set_xticks([])
                ax.set_yticks([])
                path = images_dir / f"{r['id']}{suffix}.png" if r else None
                if path is None or not path.exists():
                    ax.set_axis_off()
                    continue
                with PILImage.open(path) as im:
                    data = im.convert("L" if suffix else "RGB")
                    kw = {"cmap": "magma", "vmin": 0, "vmax": 255} if suffix else {}
                    ax.imshow(data, **kw)
                what = "|K*D|" if suffix else f"{shading} L{_level_text(level)}"
                ax.set_title(what, fontsize=7)
    fig.suptitle(
        f"{base}, {normals} normals: images and band maps |K * D| "
        f"(white = {BAND_MAP_FULL_SCALE * 100:g} % of the mean luminance)",
        fontsize=9,
    )
    fig.tight_layout()
    return True


def _legend(ax) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)


def _level_text(x: float) -> str:
    return f"{int(x)}" if float(x).is_integer() else f"{x:.1f}"


def _pos(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
