"""The study charts: matplotlib on the Agg canvas (PNG files, never a window).

- ``convergence.png``: RMS error against face count, log-log, one panel per base, one line
  per shading mode, normals weighting and mesh variant (simplified, silhouette refined),
  labelled with its fitted convergence order in h.
- ``sbc.png``: spurious band contrast against level with the 0.5 % visibility line.
- ``pareto.png``: total render time against RMS error, the Pareto front marked, numbered
  and listed beside the plot (the speed-versus-accuracy chart).
- ``silhouette.png``: mean silhouette error against level with the theoretical
  R_px (1 - cos(t/2)) curve (first normals weighting: the outline does not depend on it).
- ``contact_sheet.png``: rendered images beside their band maps |K * D| (plain meshes).

The conditions charted are the first value of each condition axis (reflection, size, ppd,
free axes) so one chart compares like with like; the tables hold every row. Each surface
of the ``surface`` axis gets its own charts: the first surface's under the names above,
the others' prefixed with the surface (``torus-1-0.25-convergence.png``); the theoretical
silhouette curve is the sphere's and is drawn on the sphere only.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any

from ..files import make_folder
from ..vocabulary import SHADINGS
from .convergence import series_order, theoretical_silhouette_px
from .figures import Chart, draw_charts, plain_log_ticks
from .rows import (
    BAND_MAP_FULL_SCALE,
    METRICS,
    SBC_VISIBLE,
    bases_in_order,
    condition_keys,
    contact_sheet,
    fineness,
    in_order,
    is_plain,
    ok_rows,
    on_surface,
    pareto_front,
    positive,
    primary_rows,
    series,
    surfaces_in_order,
    variant,
    without_void_variants,
)
from .style import LINE_STYLES, MARKERS, cycled, overlap_size, shading_color
from .words import config_words, fineness_label, variant_label


def make_charts(rows: list[dict[str, Any]], charts_dir: Path, images_dir: Path) -> dict[str, Path]:
    """Draw every chart the rows allow, for each surface (side by side: ``draw_charts``);
    returns name -> PNG path (charts without data are left out)."""
    charts: list[Chart] = []
    surfaces = surfaces_in_order(ok_rows(rows))
    for surface, prefix in zip(surfaces, chart_prefixes(surfaces), strict=True):
        charts += _surface_charts(on_surface(rows, surface), charts_dir, images_dir, prefix)
    return draw_charts(charts)


def chart_prefixes(surfaces: list[str]) -> list[str]:
    """Each surface's chart file-name prefix, in order: none for the first, its slug for the
    others, with its place appended where a slug repeats (loop:a/cube.obj and
    loop:b/cube.obj: 'loop-cube-', 'loop-cube-3-'), so no surface's charts replace
    another's."""
    out, seen = [], set()
    for i, surface in enumerate(surfaces):
        base = slug = surface_slug(surface)
        n = i + 1
        while i and slug in seen:  # (a suffixed slug may be another surface's own)
            slug, n = f"{base}-{n}", n + 1
        seen.add(slug)
        out.append(f"{slug}-" if i else "")
    return out


def surface_slug(surface: str) -> str:
    """A surface as a file name's part: 'torus-1-0.25', 'loop-cube'."""
    kind, _, rest = surface.partition(":")
    if kind == "loop":
        return f"loop-{Path(rest).stem}"
    return "-".join([kind, *rest.split(":")]) if rest else kind


def _surface_charts(rows, charts_dir: Path, images_dir: Path, prefix: str) -> list[Chart]:
    """The charts of one surface's rows, to draw (``figures.Chart``)."""
    rows = primary_rows(rows)
    if not rows:
        return []
    make_folder(charts_dir)
    conditions = ", ".join(f"{k} {rows[0].get(k)}" for k in condition_keys(rows))

    def chart(draw):
        def drawn(fig) -> bool:
            if not draw(fig, rows):
                return False
            fig.text(0.995, 0.005, conditions, ha="right", va="bottom", fontsize=7, color="0.4")
            return True

        return drawn

    return [
        (f"{prefix}{name}", charts_dir / f"{prefix}{name}.png", chart(draw))
        for name, draw in (
            ("convergence", _convergence),
            ("sbc", _sbc),
            ("pareto", _pareto),
            ("silhouette", _silhouette),
            ("contact_sheet", lambda fig, r: _contact_sheet(fig, r, images_dir)),
        )
    ]


def _panels(fig, rows):
    """(base, data axes, legend axes) per base: a row of panels, each with an axes of its own
    below it for its legend (``_legend``)."""
    bases = bases_in_order(rows)
    grid = fig.subplots(2, len(bases), squeeze=False, gridspec_kw={"height_ratios": [3, 1]})
    for key in grid[1]:
        key.set_axis_off()
    return list(zip(bases, grid[0], grid[1], strict=True))


def _lines(rows, base):
    """(label stem, colour, style, marker, group) per series of one base: colour by shading,
    line style by normals weighting, marker by mesh variant."""
    groups = [g for g in series(rows).values() if g[0]["base"] == base]
    normals = sorted({g[0]["normals"] for g in groups})
    variants = sorted({variant(g[0]) for g in groups}, key=lambda v: [x or 0 for x in v])
    for g in groups:
        r = g[0]
        style = cycled(LINE_STYLES, normals.index(r["normals"]))
        marker = cycled(MARKERS, variants.index(variant(r)))
        stem = f"{r['shading']}, {r['normals']}{variant_label(r)}"
        yield stem, shading_color(r["shading"]), style, marker, g


def _convergence(fig, rows) -> bool:
    metric = METRICS["rms"]
    drew, legend_rows = False, []
    for base, ax, key in _panels(fig, rows):
        for stem, color, style, marker, g in _lines(rows, base):
            pts = [(r["n_faces"], r[metric]) for r in g if positive(r.get(metric))]
            if len(pts) < 2:
                continue
            # a variant's edges are not uniformly shorter: no order in h to fit
            fit = series_order(g, metric) if is_plain(g[0]) else None
            order = "n/a" if fit is None else f"{fit.order:.2f}"
            ax.loglog(
                *zip(*pts, strict=True),
                style,
                marker=marker,
                color=color,
                label=f"{stem}: order {order}",
            )
            drew = True
        ax.set_title(base)
        ax.set_xlabel("faces")
        ax.set_ylabel("RMS error (1/255)")
        ax.grid(True, which="both", alpha=0.3)
        legend_rows.append(_legend(ax, key))
    fig.suptitle("Shading error against face count (order: slope of log error vs log h)")
    _fit_legends(fig, legend_rows)
    return drew


def _sbc(fig, rows) -> bool:
    metric = METRICS["sbc"]
    drew, legend_rows = False, []
    for base, ax, key in _panels(fig, rows):
        for stem, color, style, marker, g in _lines(rows, base):
            pts = [(fineness(r), 100 * r[metric]) for r in g if positive(r.get(metric))]
            if pts:
                ax.semilogy(*zip(*pts, strict=True), style, marker=marker, color=color, label=stem)
                drew = True
        ax.axhline(100 * SBC_VISIBLE, color="k", lw=1, label="0.5 % visibility")
        ax.set_title(base)
        ax.set_xlabel("level" if base != "uv" else "icosphere level of equal faces")
        ax.set_ylabel("spurious band contrast (%)")
        ax.grid(True, which="both", alpha=0.3)
        legend_rows.append(_legend(ax, key))
    fig.suptitle("Mach bands: spurious band contrast against level")
    _fit_legends(fig, legend_rows)
    return drew


def _pareto(fig, rows) -> bool:
    metric = METRICS["rms"]
    pts = [r for r in rows if positive(r.get(metric)) and positive(r.get("time_total"))]
    pts = without_void_variants(pts)  # a refinement that split nothing is the plain row
    if not pts:
        return False
    grid = fig.subplots(2, 2, gridspec_kw={"width_ratios": [2.2, 1.0], "height_ratios": [3, 1]})
    (ax, side), (key, spare) = grid
    key.set_axis_off()
    spare.set_axis_off()
    for shading in in_order((r["shading"] for r in pts), SHADINGS):
        sel = [r for r in pts if r["shading"] == shading]
        if sel:
            ax.scatter(
                [1e3 * r["time_total"] for r in sel],
                [r[metric] for r in sel],
                color=shading_color(shading),
                alpha=0.5,
                s=18,
                label=shading,
            )
    front = pareto_front(pts, "time_total", metric)
    xs, ys = [1e3 * r["time_total"] for r in front], [r[metric] for r in front]
    ax.plot(xs, ys, "k-", drawstyle="steps-post", lw=1, label="Pareto front")
    ax.scatter(xs, ys, facecolors="none", edgecolors="k", s=90)
    for i, (x, y) in enumerate(zip(xs, ys, strict=True), 1):
        ax.annotate(str(i), (x, y), fontsize=8, xytext=(5, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    plain_log_ticks(ax.xaxis)
    ax.set_xlabel("total render time (ms, median of repeats)")
    ax.set_ylabel("RMS error (1/255)")
    ax.set_title("Speed against accuracy: the Pareto front (no row is faster and more accurate)")
    ax.grid(True, which="both", alpha=0.3)
    legend_rows = _legend(ax, key)
    side.set_axis_off()
    lines = ["The Pareto front, fastest first:"]
    for i, r in enumerate(front, 1):
        text = (
            f"{i}. {config_words(r).replace(' shading', '')}: {r['n_faces']} faces, "
            f"{1e3 * r['time_total']:.1f} ms, RMS {r[metric]:.2f}"
        )
        lines.append(textwrap.fill(text, width=66, subsequent_indent="    "))
    side.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", fontsize=7)
    _fit_legends(fig, [legend_rows], plot_in=max(3.0, 0.32 * len(front)))
    return True


def _silhouette(fig, rows) -> bool:
    metric = METRICS["silhouette"]
    drew, legend_rows = False, []
    for base, ax, key in _panels(fig, rows):
        normals = next(r["normals"] for r in rows if r["base"] == base)
        theory = {}
        variants: list[tuple] = []
        for stem, color, _, _, g in _lines(rows, base):
            r0 = g[0]
            if r0["normals"] != normals:
                continue
            if variant(r0) not in variants:
                variants.append(variant(r0))
            style = cycled(LINE_STYLES, variants.index(variant(r0)))
            size = overlap_size(r0["shading"])  # the shading modes' markers coincide
            pts = [(fineness(r), r[metric]) for r in g if positive(r.get(metric))]
            if pts:
                ax.semilogy(
                    *zip(*pts, strict=True),
                    style,
                    marker="o",
                    ms=size,
                    color=color,
                    label=stem.replace(f", {normals}", ""),
                )
                drew = True
            if variant(r0) == variants[0] and (r0.get("surface") or "sphere") == "sphere":
                for r in g:  # (a scene of objects has no one sphere: no radius, no theory)
                    if positive(r.get("radius_px")):
                        theory[fineness(r)] = theoretical_silhouette_px(r)
        if theory:
            xs = sorted(theory)
            ax.semilogy(
                xs,
                [theory[x] for x in xs],
                "k--",
                lw=1.5,
                label="theory R (1 - cos(t/2))",
            )
        ax.set_title(f"{base} ({normals} normals)")
        ax.set_xlabel("level" if base != "uv" else "icosphere level of equal faces")
        ax.set_ylabel("mean silhouette error (px)")
        ax.grid(True, which="both", alpha=0.3)
        legend_rows.append(_legend(ax, key))
    fig.suptitle(
        "The polygonal silhouette: no shading mode changes it (the markers overlap)\n"
        "theory: R = on-screen radius in px, t = central angle of a mean-length edge",
        fontsize=10,
    )
    _fit_legends(fig, legend_rows, top_in=0.3)
    return drew


def _contact_sheet(fig, rows, images_dir: Path) -> bool:
    from PIL import Image as PILImage

    sheet = contact_sheet(rows)
    if sheet is None or not any(
        (images_dir / f"{r['id']}.png").exists() for r in sheet.cells.values()
    ):
        return False
    base, normals, shadings, levels, cells = (
        sheet.base, sheet.normals, sheet.shadings, sheet.levels, sheet.cells
    )  # fmt: skip
    if len(levels) > 5:
        levels = [levels[round(i * (len(levels) - 1) / 4)] for i in range(5)]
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
                what = "|K*D|" if suffix else f"{shading} {fineness_label(r)}"
                ax.set_title(what, fontsize=7)
    fig.suptitle(
        f"{base}, {normals} normals: images and band maps |K * D| "
        f"(white = {BAND_MAP_FULL_SCALE * 100:g} % of the mean luminance)",
        fontsize=9,
    )
    fig.tight_layout()
    return True


#: inches of one legend row at font size 7, of one character of a label, and of the marker
_LEGEND_ROW_IN = 0.155
_LEGEND_CHAR_IN = 0.052
_LEGEND_MARK_IN = 0.5


def _legend(ax, key) -> int:
    """The legend of ``ax``'s lines drawn in ``key``, an axes of its own below it, so it never
    covers the data (a study's panel can have a dozen lines, and the 0.5 % line runs low);
    returns its number of rows."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return 0
    width_in = key.figure.get_figwidth() * key.get_position().width
    column_in = _LEGEND_MARK_IN + _LEGEND_CHAR_IN * max(len(t) for t in labels)
    ncol = max(1, min(len(handles), int(width_in / column_in)))
    key.legend(
        handles, labels, loc="upper center", fontsize=7, ncol=ncol, frameon=False, borderaxespad=0
    )
    return math.ceil(len(handles) / ncol)


def _fit_legends(fig, legend_rows: list[int], plot_in: float = 3.0, top_in: float = 0.0) -> None:
    """Size the figure for its panels (``plot_in`` inches high) and the legends below them
    (the longest of ``legend_rows``), plus ``top_in`` for a long title, then lay it out."""
    legend_in = 0.2 + _LEGEND_ROW_IN * max(legend_rows, default=0)
    fig.axes[0].get_gridspec().set_height_ratios([plot_in, legend_in])
    fig.set_size_inches(fig.get_figwidth(), plot_in + legend_in + 1.0 + top_in)
    fig.tight_layout()
