"""The study report (Markdown): conditions, recommendation, findings, charts, tables, failures.

Every number in the findings is computed here from the measured rows; a finding the study
cannot support (its axis was not swept, its metric not measured) says so and what to add.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from ..io import atomic_write_bytes
from .charts import SBC_VISIBLE, primary_rows
from .convergence import fineness, ok_rows, series, series_order
from .recommend import CONFIG_KEYS, config_words
from .study import METRICS, NOISE_FLOOR_255

_AVERAGED = ("uniform", "area", "angle")
_IRREGULAR = {"icosahedron": 5, "tetrahedron": 3, "octahedron": 4}


def write_report(out: Path, spec, rows, missing, charts, recommendations) -> Path:
    """Write ``out/report.md`` and return its path."""
    text = render_report(spec, rows, missing, charts, recommendations, out)
    path = out / "report.md"
    atomic_write_bytes(path, text.encode())
    return path


def render_report(spec, rows, missing, charts, recommendations, out: Path) -> str:
    ok = ok_rows(rows)
    failed = [r for r in rows if r["status"] != "ok"]
    prim = primary_rows(rows)
    parts = [f"# meshlight study: {spec.name}", ""]
    parts += _conditions(spec, rows, ok, failed, missing, out)
    parts += ["## Recommendation: model no more than the scene needs", ""]
    parts += [
        "Cheapest means the lowest measured total render time (build + normals + rasterize "
        "+ shade, each the median of the repeats).",
        "",
    ]
    parts += [f"- {r.describe()}" for r in recommendations] or ["- No successful rows yet."]
    parts += ["", "## Findings", ""]
    for title, fn in (
        ("Convergence orders", _orders),
        ("Flat shading's Mach bands", _mach_bands),
        ("Gouraud shading and the specular highlight", lambda rows: _highlight(rows, spec)),
        ("The UV sphere's poles", _uv_poles),
        ("Phong reflection's cut at r . v = 0 against Blinn-Phong", _reflection),
        ("Averaged normals at the irregular vertices", _averaged_normals),
        ("The polygonal silhouette that no shading fixes", _silhouette),
    ):
        parts += [f"### {title}", "", *fn(prim if fn is not _reflection else ok), ""]
    if charts:
        parts += ["## Charts", ""]
        for name, path in charts.items():
            parts += [f"![{name}]({path.relative_to(out).as_posix()})", ""]
    parts += ["## Rows", "", *_table(rows), ""]
    if failed:
        parts += ["## Failures", ""]
        parts += [f"- `{r['id']}` ({_params(r)}): {r['status']}: {r['error']}" for r in failed]
        parts += [""]
    return "\n".join(parts)


def _conditions(spec, rows, ok, failed, missing, out) -> list[str]:
    scene = spec.scene
    material = scene.get("material", {})
    lights = scene.get("lights", [])
    sizes = sorted({r["size"] for r in ok})
    ppds = sorted({r["ppd"] for r in ok})
    radius = sorted({round(r["radius_px"], 1) for r in ok if _finite(r.get("radius_px"))})
    lines = [
        f"{len(ok)} rows measured, {len(failed)} failed, {len(missing)} not computed "
        f"(study kind: {spec.kind}; repeats per row: {spec.repeats}).",
        "",
        f"- Image sizes: {', '.join(f'{s} x {s}' for s in sizes) or '-'} px; pixels per "
        f"degree: {', '.join(f'{p:g}' for p in ppds) or '-'}; on-screen sphere radius: "
        f"{', '.join(f'{x:g}' for x in radius) or '-'} px.",
        f"- Lights: {len(lights) or 'the OpenGL default headlight'}; material specular "
        f"{material.get('specular', [0, 0, 0])}, shininess {material.get('shininess', 0)}.",
        "- Errors are against the exact reference on the interior mask (n . v >= 0.3), in "
        "units of 1/255; SBC is relative to the mean reference luminance.",
        f"- Findings and charts use the first value of each condition axis; the table and "
        f"results.csv / results.json in `{out.name}` hold every row.",
        "",
    ]
    if missing:
        lines += [
            f"**{len(missing)} rows are missing** (the study was interrupted): "
            f"`meshlight study --resume {out}` computes only those.",
            "",
        ]
    return lines


def _orders(rows) -> list[str]:
    groups = series(rows)
    if not groups:
        return ["No successful rows."]
    lines = [
        "Slope of log(error) against log(h), h = mean edge length, over the levels with "
        f"error above the noise floor ({NOISE_FLOOR_255}/255).",
        "",
        "| base | normals | shading | reflection | levels | order (RMS) | order (p99) "
        "| order (max) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in groups.values():
        r = g[0]
        fits = [series_order(g, METRICS[m]) for m in ("rms", "p99", "max")]
        n = max((f.n_points for f in fits if f), default=0)
        lines.append(
            f"| {r['base']} | {r['normals']} | {r['shading']} | {r['reflection']} | {n} | "
            + " | ".join("n/a" if f is None else f"{f.order:.2f}" for f in fits)
            + " |"
        )
    return lines


def _reading(sbc: float) -> str:
    if sbc < SBC_VISIBLE:
        return "invisible"
    if sbc < 0.01:
        return "borderline"
    return "visible" if sbc < 0.05 else "obvious"


def _mach_bands(rows) -> list[str]:
    metric = METRICS["sbc"]
    out = []
    for base in _bases(rows):
        normals = _first(rows, base, "normals")
        by_shading = {
            s: sorted(
                (
                    r
                    for r in rows
                    if r["base"] == base
                    and r["normals"] == normals
                    and r["shading"] == s
                    and _finite(r.get(metric))
                ),
                key=fineness,
            )
            for s in ("flat", "gouraud", "phong")
        }
        if not by_shading["flat"]:
            continue
        bits = []
        for s, g in by_shading.items():
            if not g:
                continue
            below = [r for r in g if r[metric] < SBC_VISIBLE]
            first = (
                f"drops below 0.5 % at level {_lv(below[0])}"
                if below
                else f"stays above 0.5 % through level {_lv(g[-1])}, the finest measured"
            )
            bits.append(
                f"{s} shading {first} (SBC {100 * g[0][metric]:.2f} % at level {_lv(g[0])}, "
                f"{100 * g[-1][metric]:.2f} % at level {_lv(g[-1])}, {_reading(g[-1][metric])})"
            )
        out.append(f"- {base}, {normals} normals: " + "; ".join(bits) + ".")
        flat, gour = by_shading["flat"], by_shading["gouraud"]
        common = sorted({fineness(r) for r in flat} & {fineness(r) for r in gour})
        if common:
            lv = common[-1]
            f = next(r for r in flat if fineness(r) == lv)
            g = next(r for r in gour if fineness(r) == lv)
            if g[metric] > 0:
                out.append(
                    f"  At level {_lv(f)} flat shading's steps give {f[metric] / g[metric]:.1f}"
                    f" times Gouraud's band contrast (Gouraud's kinks still leave "
                    f"{100 * g[metric]:.2f} %)."
                )
    return out or ['Not measured: sweep shading = ["flat", ...] with an SBC metric.']


def _highlight(rows, spec) -> list[str]:
    key = METRICS.get("highlight")
    material = spec.scene.get("material", {})
    spec_col = material.get("specular", [0.0, 0.0, 0.0])
    shiny = any(float(c) > 0 for c in spec_col[:3])
    swept = any(k.startswith("material.") for k in spec.axes)
    if not (shiny or swept):
        return [
            "Not measured: the scene's material has no specular colour (OpenGL's default), so "
            "there is no highlight to lose. Add [scene.material] specular and shininess."
        ]
    if key is None or not any(_finite(r.get(key)) for r in rows):
        return ["Not measured: the rows carry no highlight metric."]
    out = []
    for base in _bases(rows):
        normals = _first(rows, base, "normals")
        g = {
            s: sorted(
                (
                    r
                    for r in rows
                    if r["base"] == base
                    and r["normals"] == normals
                    and r["shading"] == s
                    and _finite(r.get(key))
                ),
                key=fineness,
            )
            for s in ("gouraud", "phong")
        }
        if not (g["gouraud"] and g["phong"]):
            continue
        pos = METRICS["highlight_position"]
        for pick, word in ((0, "coarsest"), (-1, "finest")):
            go, ph = g["gouraud"][pick], g["phong"][pick]
            out.append(
                f"- {base}, {word} level {_lv(go)}: the brightest pixel is "
                f"{go[key]:+.1f}/255 off the exact peak with Gouraud shading and "
                f"{ph[key]:+.1f}/255 with Phong shading; the peak sits "
                f"{go.get(pos, math.nan):.1f} px and {ph.get(pos, math.nan):.1f} px from the "
                "exact one."
            )
    if out:
        out.append(
            "  Gouraud shading can only interpolate the colours of the vertices: a highlight "
            "smaller than a face that falls between vertices is dimmed or lost (negative "
            "values), Phong shading evaluates it at every pixel."
        )
    return out or ["Not measured: needs both gouraud and phong rows with a highlight metric."]


def _uv_poles(rows) -> list[str]:
    uv = [r for r in rows if r["base"] == "uv"]
    other = [r for r in rows if r["base"] != "uv"]
    if not uv or not other:
        return ['Not measured: sweep base = ["uv", "icosahedron", ...] to compare.']
    angle = _quality_key(rows, "angle_min_deg")
    ratio = _quality_key(rows, "face_area_ratio")
    out = []
    for r in uv:
        if r["shading"] != uv[0]["shading"] or r["normals"] != uv[0]["normals"]:
            continue
        peers = [o for o in other if o["shading"] == r["shading"] and o["normals"] == r["normals"]]
        if not peers:
            continue
        o = min(peers, key=lambda o: abs(math.log(o["n_faces"] / r["n_faces"])))
        text = (
            f"- UV {r['stacks']} x {r['slices']} ({r['n_faces']} faces) against {o['base']} "
            f"{_tess(o)} ({o['n_faces']} faces), {r['shading']} shading: max error "
            f"{r[METRICS['max']]:.2f} vs {o[METRICS['max']]:.2f}, RMS {r[METRICS['rms']]:.2f} "
            f"vs {o[METRICS['rms']]:.2f} (1/255)"
        )
        if angle:
            text += f"; smallest angle {r[angle]:.2f} vs {o[angle]:.2f} degrees"
        if ratio:
            text += f"; face area ratio max/min {r[ratio]:.1f} vs {o[ratio]:.1f}"
        out.append(text + ".")
    if out:
        out.append(
            "  The UV sphere's thin triangles are the fans at its two poles, where all slices "
            "meet; the subdivided polyhedra have no such point."
        )
    return out or ["Not measured."]


def _reflection(rows) -> list[str]:
    refl = {r["reflection"] for r in rows}
    if not {"phong", "blinn-phong"} <= refl:
        return ['Not measured: sweep reflection = ["blinn-phong", "phong"].']
    keys = [*CONFIG_KEYS, "size", "ppd"]
    pairs = {}
    for r in rows:
        pairs.setdefault(tuple(r.get(k) for k in keys), {})[r["reflection"]] = r
    both = [p for p in pairs.values() if len(p) == 2]
    if not both:
        return ["Not measured: no configuration was run with both reflection models."]
    worst = max(both, key=lambda p: p["phong"][METRICS["max"]] - p["blinn-phong"][METRICS["max"]])
    ph, bl = worst["phong"], worst["blinn-phong"]
    sbc = METRICS["sbc"]
    higher = sum(p["phong"][METRICS["max"]] > p["blinn-phong"][METRICS["max"]] for p in both)
    return [
        f"- In {higher} of {len(both)} configurations the mirror-vector (Phong) reflection has the "
        f"larger max error. Largest gap: {config_words(ph)}: max error "
        f"{ph[METRICS['max']]:.2f} vs {bl[METRICS['max']]:.2f}, SBC {100 * ph[sbc]:.2f} % vs "
        f"{100 * bl[sbc]:.2f} % (Phong vs Blinn-Phong).",
        "  The specular term max(r . v, 0)^s has a kink where r . v = 0; Blinn's n . h is "
        "smoother there.",
    ]


def _averaged_normals(rows) -> list[str]:
    out = []
    groups = series(rows)
    for base in _bases(rows):
        if base == "uv":
            continue
        for shading in ("phong", "gouraud"):
            gs = [g for g in groups.values() if g[0]["base"] == base and g[0]["shading"] == shading]
            avg = [g for g in gs if g[0]["normals"] in _AVERAGED]
            exact = [g for g in gs if g[0]["normals"] in ("max", "exact")]
            if not (avg and exact):
                continue
            words = []
            for g in (*avg, *exact):
                fr, fm = series_order(g, METRICS["rms"]), series_order(g, METRICS["max"])
                words.append(f"{g[0]['normals']}: order {_o(fr)} (RMS), {_o(fm)} (max)")
            out.append(
                f"- {base} (irregular vertices of valence {_IRREGULAR[base]}), {shading} "
                f"shading: " + "; ".join(words) + "."
            )
            break
    return out or [
        'Not measured: sweep normals = ["uniform", "max"] with phong shading on a subdivided base.'
    ]


def _silhouette(rows) -> list[str]:
    metric = METRICS["silhouette"]
    out = []
    for base in _bases(rows):
        normals = _first(rows, base, "normals")
        by_level: dict[float, dict[str, float]] = {}
        for r in rows:
            if r["base"] == base and r["normals"] == normals and _finite(r.get(metric)):
                by_level.setdefault(fineness(r), {})[r["shading"]] = r[metric]
        if not by_level:
            continue
        levels = sorted(by_level)
        spread = [
            (max(v.values()) - min(v.values())) / max(max(v.values()), 1e-12)
            for v in by_level.values()
            if len(v) > 1
        ]
        means = [sum(by_level[lv].values()) / len(by_level[lv]) for lv in levels]
        text = (
            f"- {base}: mean silhouette error {means[0]:.2f} px at level {_lvx(levels[0])} to "
            f"{means[-1]:.2f} px at level {_lvx(levels[-1])}"
        )
        if spread:
            text += (
                f"; the shading modes differ by at most {100 * max(spread):.1f} % at any level "
                "(the outline is the mesh's, whatever the shading)"
            )
        steps = [a / b for a, b in zip(means, means[1:], strict=False) if b > 0]
        if steps:
            text += f"; each level divides it by {min(steps):.1f}-{max(steps):.1f} (theory: 4)"
        out.append(text + ".")
    return out or ["Not measured: the rows carry no silhouette metric."]


def _table(rows) -> list[str]:
    lines = [
        "| # | shading | tessellation | normals | reflection | size | faces | time (ms) "
        "| RMS | max | SBC (%) | silhouette (px) | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ok = r["status"] == "ok"

        def f(key, scale=1.0, fmt=".2f", r=r, ok=ok):
            v = r.get(key)
            return f"{scale * v:{fmt}}" if ok and _finite(v) else "-"

        lines.append(
            f"| {r['index']} | {r['shading']} | {r['base']} {_tess(r)} | {r['normals']} | "
            f"{r['reflection']} | {r['size']} | {r.get('n_faces', '-') if ok else '-'} | "
            f"{f('time_total', 1e3, '.1f')} | {f(METRICS['rms'])} | {f(METRICS['max'])} | "
            f"{f(METRICS['sbc'], 100)} | {f(METRICS['silhouette'])} | {r['status']} |"
        )
    return lines


# ---- small helpers ------------------------------------------------------------------------------
def _bases(rows) -> list[str]:
    out: list[str] = []
    for r in rows:
        if r["base"] not in out:
            out.append(r["base"])
    return out


def _first(rows, base, key):
    return next(r[key] for r in rows if r["base"] == base)


def _tess(r) -> str:
    if r["base"] == "uv":
        return f"{r['stacks']} x {r['slices']}"
    return f"level {r['level']}" if r.get("level") is not None else f"frequency {r['frequency']}"


def _lv(r) -> str:
    return _lvx(fineness(r))


def _lvx(x: float) -> str:
    return f"{int(x)}" if float(x).is_integer() else f"{x:.1f}"


def _o(fit) -> str:
    return "n/a" if fit is None else f"{fit.order:.2f}"


def _params(r) -> str:
    return f"{r['shading']}, {r['base']} {_tess(r)}, {r['normals']} normals, size {r['size']}"


def _quality_key(rows, name: str) -> str | None:
    """``q_<name>`` when every row has it measured (quality.py's key), else None."""
    key = f"q_{name}"
    return key if all(_finite(r.get(key)) for r in rows) else None


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
