"""The mesh study's recommendation, charts and report (``mesh_study.py`` runs it).

- ``errors_vs_faces.png``: the RMS error, SBC and silhouette error against the face count,
  one line per backend, solid simplified only, dashed refined onto the original, the
  thresholds as grey lines.
- ``images.png``: the reference, then for each backend its coarsest meshes (simplified, and
  refined where swept) beside their error maps |I - I_ref| (white at
  ``mesh_study.ERROR_MAP_FULL_SCALE``/255), the recommended row first.

The recommendation is the row with the fewest faces meeting every threshold; every number of
the report comes from the rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..files import atomic_write_bytes, make_folder
from ..vocabulary import SIMPLIFY_METHODS
from .figures import figure, log_axes, save_png
from .recommend import meets
from .report import appendix
from .rows import METRICS, THRESHOLDS, finite, in_order, ok_rows
from .style import LINE_STYLES, method_color
from .words import threshold_words


def recommend_mesh(rows: list[dict[str, Any]], thresholds: dict[str, float]):
    """The successful row with the fewest faces that meets every threshold (ties: the
    faster), or None."""
    good = [r for r in ok_rows(rows) if meets(r, thresholds)]
    return min(good, key=lambda r: (r["n_faces"], r["time_total"]), default=None)


def row_words(r: dict[str, Any]) -> str:
    """'the original (69451 faces)', 'fast at 10 % of the faces, refined to 0.5 px (7230
    faces)'."""
    if r.get("method") is None:
        return f"the original ({r['n_faces']} faces)"
    text = f"{r['method']} at {100 * r['ratio']:g} % of the faces"
    if r.get("refine_silhouette") is not None:
        text += f", its silhouette refined onto the original to {r['refine_silhouette']:g} px"
    return f"{text} ({r['n_faces']} faces)"


def row_label(r: dict[str, Any]) -> str:
    """'original, 69451 faces', 'fast 10 %, refined 0.5 px, 7230 faces' (a picture's title)."""
    if r.get("method") is None:
        return f"original, {r['n_faces']} faces"
    refined = (
        "" if r.get("refine_silhouette") is None else f", refined {r['refine_silhouette']:g} px"
    )
    return f"{r['method']} {100 * r['ratio']:g} %{refined}, {r['n_faces']} faces"


def _measured(r: dict[str, Any]) -> str:
    return ", ".join(
        f"{t.name} {t.words(r[METRICS[t.metric]], '.2f')}"
        for t in THRESHOLDS
        if finite(r.get(METRICS[t.metric]))
    )


# ---- charts -------------------------------------------------------------------------------
def make_charts(rows, charts_dir: Path, images_dir: Path, thresholds) -> dict[str, Path]:
    """Draw the charts the rows allow (``thresholds`` drawn as lines); returns name -> PNG
    path."""
    ok = ok_rows(rows)
    if not ok:
        return {}
    make_folder(charts_dir)
    out = {}
    fig = _errors_chart(ok, thresholds)
    if fig is not None:
        out["errors_vs_faces"] = save_png(fig, charts_dir / "errors_vs_faces.png")
    fig = _images_chart(ok, images_dir)
    if fig is not None:
        out["images"] = save_png(fig, charts_dir / "images.png")
    return out


def _errors_chart(ok, thresholds):
    simplified = [r for r in ok if r.get("method") is not None]
    if not simplified:
        return None
    fig = figure(12, 3.8)
    panels = fig.subplots(1, len(THRESHOLDS))
    original = next((r for r in ok if r.get("method") is None), None)
    bounds = list(dict.fromkeys(r.get("refine_silhouette") for r in simplified))
    for ax, t in zip(panels, THRESHOLDS, strict=True):
        metric = METRICS[t.metric]
        for method in in_order((r["method"] for r in simplified), SIMPLIFY_METHODS):
            for i, b in enumerate(bounds):
                pts = sorted(
                    (r["n_faces"], r[metric] * t.scale)
                    for r in simplified
                    if r["method"] == method
                    and r.get("refine_silhouette") == b
                    and finite(r.get(metric))
                    and r[metric] > 0
                )
                if pts:
                    label = method + ("" if b is None else f", refined {b:g} px")
                    ax.plot(*zip(*pts, strict=True), LINE_STYLES[i % len(LINE_STYLES)],
                            marker="o", color=method_color(method), label=label)  # fmt: skip
        if original is not None and finite(original.get(metric)) and original[metric] > 0:
            ax.plot([original["n_faces"]], [original[metric] * t.scale], "k*", ms=10,
                    label="original")  # fmt: skip
        ax.axhline(t.scale * thresholds[t.key], color="0.5", lw=1)
        ax.set_xlabel("faces")
        ax.set_ylabel(f"{t.quantity} ({t.unit_name})")
        ax.grid(True, which="both", alpha=0.3)
        if ax.has_data():
            log_axes(ax)
    if panels[0].get_legend_handles_labels()[0]:  # (every error 0: nothing on log axes)
        panels[0].legend(fontsize=7)
    fig.suptitle("Errors against the original rendered Phong and supersampled (grey: threshold)")
    fig.tight_layout()
    return fig


def _images_chart(ok, images_dir: Path):
    from PIL import Image as PILImage

    original = next((r for r in ok if r.get("method") is None), None)
    ref = images_dir / f"{original['id']}-reference.png" if original else None
    picks = []
    for method in in_order((r["method"] for r in ok if r.get("method")), SIMPLIFY_METHODS):
        mine = [r for r in ok if r.get("method") == method]
        coarsest = min(r["ratio"] for r in mine)
        picks += [r for r in mine if r["ratio"] == coarsest]
    if original is not None:
        picks.insert(0, original)
    picks = [r for r in picks if (images_dir / f"{r['id']}.png").exists()]
    if not picks or ref is None or not ref.exists():
        return None
    fig = figure(2.2 * (1 + 2), 2.3 * len(picks))
    grid = fig.subplots(len(picks), 3, squeeze=False)
    for row_axes, r in zip(grid, picks, strict=True):
        cells = (
            (ref, "reference (Phong, supersampled)"),
            (images_dir / f"{r['id']}.png", row_label(r)),
            (images_dir / f"{r['id']}-error.png", _measured(r)),
        )
        for ax, (path, title) in zip(row_axes, cells, strict=True):
            with PILImage.open(path) as im:
                ax.imshow(im.convert("RGB"))
            ax.set_title(title, fontsize=6)
            ax.axis("off")
    fig.tight_layout()
    return fig


# ---- the report ---------------------------------------------------------------------------
def write_report(out: Path, spec, rows, missing, charts: dict[str, Path]) -> Path:
    """Write ``out/report.md`` and return its path."""
    path = out / "report.md"
    atomic_write_bytes(path, render_report(spec, rows, missing, charts, out).encode())
    return path


def render_report(spec, rows, missing, charts, out: Path) -> str:
    ok = ok_rows(rows)
    failed = [r for r in rows if r["status"] != "ok"]
    image = spec.scene.get("image", {})
    w, h = image.get("width", 512), image.get("height", 512)
    s = spec.reference_samples
    parts = [f"# meshlight study: {Path(spec.mesh).name}", ""]
    parts += [
        f"{len(ok)} rows measured, {len(failed)} failed, {len(missing)} not computed.",
        "",
        f"- The mesh `{spec.mesh}` simplified by {', '.join(spec.methods)} to "
        f"{', '.join(f'{100 * r:g} %' for r in spec.ratios)} of its faces, "
        + (
            "with and without its silhouette refined onto the original "
            f"({', '.join(f'{b:g} px' for b in spec.bounds_px if b != 'none')})"
            if any(b != "none" for b in spec.bounds_px)
            else "without refinement"
        )  # fmt: skip
        + f", rendered in the scene at {w} x {h} px.",
        f"- Reference: the original rendered with Phong shading at {s} x {s} samples per "
        "pixel. Errors: RMS shading error (1/255) and SBC over the pixels both cover; "
        "silhouette error: the coverage difference over the reference's outline length (px).",
        f"- results.csv / results.json in `{out.name}` hold every row.",
        "",
    ]
    if missing:
        parts += [
            f"**{len(missing)} rows are missing** (the study was interrupted): "
            f"`meshlight study --resume {out}` computes only those.",
            "",
        ]
    parts += ["## Recommendation: the fewest faces this view needs", ""]
    best = recommend_mesh(rows, spec.thresholds)
    limits = threshold_words(spec.thresholds)
    if best is None:
        parts.append(
            f"No row meets {limits}"
            + (
                ": not even the original at the scene's own sampling "
                "against the supersampled reference; relax the thresholds or raise image.samples."
                if ok
                else "."
            )  # fmt: skip
        )
    else:
        original = next((r for r in ok if r.get("method") is None), None)
        share = f" ({100 * best['n_faces'] / original['n_faces']:.1f} % of the original's)"
        parts.append(
            f"The fewest faces meeting {limits}: {row_words(best)}"
            + (share if original and best is not original else "")
            + f"; {_measured(best)}."
        )
        parts += ["", *_per_method(ok, spec.thresholds)]
    parts.append("")
    failures = [f"- `{r['id']}`: {r['status']}: {r.get('error', '')}" for r in failed]
    parts += appendix(out, charts, _table(rows), failures)
    return "\n".join(parts)


def _per_method(ok, thresholds) -> list[str]:
    """Per backend and refinement: the coarsest row meeting the thresholds."""
    out = []
    for method in in_order((r["method"] for r in ok if r.get("method")), SIMPLIFY_METHODS):
        for b in dict.fromkeys(r.get("refine_silhouette") for r in ok if r.get("method")):
            mine = [r for r in ok if r.get("method") == method and r.get("refine_silhouette") == b]
            good = recommend_mesh(mine, thresholds)
            how = "simplified only" if b is None else f"refined to {b:g} px"
            if good is None and mine:
                out.append(f"- {method}, {how}: no ratio swept meets the thresholds.")
            elif good is not None:
                out.append(f"- {method}, {how}: down to {row_words(good)}; {_measured(good)}.")
    return out


def _table(rows) -> list[str]:
    lines = [
        "| # | mesh | faces | time (ms) | RMS (1/255) | SBC (%) | silhouette (px) | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ok = r["status"] == "ok"

        def f(key, scale=1.0, fmt=".2f", r=r, ok=ok):
            v = r.get(key)
            return f"{scale * v:{fmt}}" if ok and finite(v) else "-"

        what = row_words(r) if ok else r["id"]
        lines.append(
            f"| {r['index']} | {what} | {r.get('n_faces', '-') if ok else '-'} | "
            f"{f('time_total', 1e3, '.1f')} | {f(METRICS['rms'])} | {f(METRICS['sbc'], 100)} "
            f"| {f(METRICS['silhouette'])} | {r['status']} |"
        )
    return lines
