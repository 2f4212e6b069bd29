"""The simplification study's charts and report (matplotlib on Agg, Markdown).

- ``simplify_tradeoff.png``: per mesh, backend time against Hausdorff, image RMS error and
  silhouette error, each point labelled with its % of faces kept, the Pareto fronts dashed.
- ``silhouette_vs_faces.png``: silhouette error against triangles, uniform levels against
  the adaptively refined sphere, and the scan simplified against simplified + refined.
- ``refined_meshes.png``: the refined meshes' front faces beside their renders.

The report's findings are computed from the rows; a backend outside the vocabulary gets a
colour and a line of its own like any other.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write_bytes, make_folder
from ..vocabulary import SIMPLIFY_METHODS as METHODS
from .figures import figure, log_axes, save_png
from .report import appendix
from .rows import in_order, pareto_front
from .simplify_rows import (
    ADAPTIVE_BASE_LEVEL,
    REFINE_RATIO,
    REFINE_SCAN,
    SIZE,
    camera_of,
    framing_scene,
    load_source,
    render_mesh,
)
from .style import method_color


def _ok(rows, kind: str, **match) -> list[dict[str, Any]]:
    return [
        r
        for r in rows
        if r["status"] == "ok"
        and r["kind"] == kind
        and all(r.get(k) == v for k, v in match.items())
    ]


def _methods(rows) -> list[str]:
    """The backends of the rows, in vocabulary order (others after)."""
    return in_order((r["method"] for r in rows), METHODS)


def make_charts(rows: list[dict[str, Any]], charts_dir: Path) -> dict[str, Path]:
    """Draw the charts the rows allow; returns name -> PNG path."""
    make_folder(charts_dir)
    out = {}
    for name, draw in (
        ("simplify_tradeoff", _tradeoff),
        ("silhouette_vs_faces", _silhouette_chart),
        ("refined_meshes", _refined_meshes),
    ):
        fig = draw(rows)
        if fig is not None:
            out[name] = save_png(fig, charts_dir / f"{name}.png")
    return out


def _tradeoff(rows):
    sources = sorted({r["mesh"] for r in _ok(rows, "simplify")})
    if not sources:
        return None
    fig = figure(11, 3.6 * len(sources))
    panels = (
        ("hausdorff_max_pct", "Hausdorff max (% of diagonal)"),
        ("image_rms_255", "image RMS error (1/255)"),
        ("silhouette_px", "silhouette error (px)"),
    )
    for i, source in enumerate(sources):
        sub = _ok(rows, "simplify", mesh=source)
        for j, (key, label) in enumerate(panels):
            ax = fig.add_subplot(len(sources), len(panels), i * len(panels) + j + 1)
            for method in _methods(sub):
                color = method_color(method)
                pts = [r for r in sub if r["method"] == method]
                ax.scatter(
                    [r["seconds"] for r in pts],
                    [r[key] for r in pts],
                    color=color,
                    label=method,
                    s=18,
                )
                for r in pts:  # which target each point is: the % of faces kept
                    ax.annotate(
                        f"{100 * r['ratio']:g}%",
                        (r["seconds"], r[key]),
                        xytext=(3, 2),
                        textcoords="offset points",
                        fontsize=6,
                        color=color,
                    )
            front = pareto_front(sub, "seconds", key)
            ax.plot(
                [r["seconds"] for r in front],
                [r[key] for r in front],
                "k--",
                lw=0.8,
                label="Pareto front",
            )
            log_axes(ax)
            ax.set_xlabel("backend time (s)")
            ax.set_ylabel(label)
            ax.set_title(f"{source} ({sub[0]['input_faces']} faces)", fontsize=9)
            if i == 0 and j == 0:
                ax.legend(fontsize=7, title="labels: % of faces kept", title_fontsize=7)
    fig.tight_layout()
    return fig


def _silhouette_chart(rows):
    uni, ada = _ok(rows, "uniform_sphere"), _ok(rows, "adaptive_sphere")
    scan = _ok(rows, "scan_silhouette")
    if not (uni or ada or scan):
        return None
    fig = figure(11, 4.2)
    ax = fig.add_subplot(1, 2, 1)
    for data, label, marker, color in (
        (uni, "uniform levels", "o", "tab:blue"),
        (ada, f"adaptive (level {ADAPTIVE_BASE_LEVEL} refined)", "s", "tab:orange"),
    ):
        data = sorted(data, key=lambda r: r["faces"])
        ax.plot(
            [r["faces"] for r in data],
            [r["silhouette_max_px"] for r in data],
            marker + "-",
            color=color,
            label=f"{label}: max",
        )
        ax.plot(
            [r["faces"] for r in data],
            [r["silhouette_px"] for r in data],
            marker + ":",
            color=color,
            alpha=0.6,
            label=f"{label}: mean",
        )
    ax.axhline(0.5, color="grey", lw=0.8, ls="--", label="0.5 px")
    log_axes(ax)
    ax.set_xlabel("triangles")
    ax.set_ylabel("silhouette error (px)")
    ax.set_title("unit sphere vs exact outline", fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 2, 2)
    for method in _methods(scan):
        color = method_color(method)
        u = sorted(
            (r for r in scan if r["method"] == method and r.get("max_error_px") is None),
            key=lambda r: r["faces"],
        )
        a = sorted(
            (r for r in scan if r["method"] == method and r.get("max_error_px") is not None),
            key=lambda r: r["faces"],
        )
        ax.plot(
            [r["faces"] for r in u],
            [r["silhouette_px"] for r in u],
            "o-",
            color=color,
            label=f"{method}: simplified",
        )
        ax.plot(
            [r["faces"] for r in a],
            [r["silhouette_px"] for r in a],
            "s--",
            color=color,
            label=f"{method}: {REFINE_RATIO:.0%} + refined",
        )
    log_axes(ax)
    ax.set_xlabel("triangles")
    ax.set_ylabel("silhouette error vs original (px)")
    ax.set_title(f"{REFINE_SCAN} vs its original render", fontsize=9)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def _refined_examples():
    """(title, scene, mesh) of the refined meshes the report shows."""
    from ..geometry.silhouette import refine_silhouette
    from ..geometry.simplify import simplify
    from ..geometry.sphere import sphere

    base = sphere("icosahedron", level=ADAPTIVE_BASE_LEVEL)
    scene = framing_scene(base)
    ball = refine_silhouette(base, camera_of(scene), max_error_px=0.5)
    original = load_source(REFINE_SCAN)
    scan_scene = framing_scene(original)
    coarse = simplify(original, ratio=REFINE_RATIO).mesh
    scan = refine_silhouette(coarse, camera_of(scan_scene), max_error_px=0.5, surface=original)
    return [
        (f"sphere L{ADAPTIVE_BASE_LEVEL} refined to 0.5 px", scene, ball),
        (f"{REFINE_SCAN} {REFINE_RATIO:.0%} refined to 0.5 px", scan_scene, scan),
    ]


def _refined_meshes(rows):
    if not (_ok(rows, "adaptive_sphere") or _ok(rows, "scan_silhouette")):
        return None
    examples = _refined_examples()
    fig = figure(11, 5.5 * len(examples))
    for i, (title, scene, mesh) in enumerate(examples):
        cam = camera_of(scene)
        win = cam.clip_to_window(cam.eye_to_clip(cam.to_eye(mesh.vertices)))
        img = render_mesh(scene, mesh)
        front = _front_faces(mesh, cam)
        ax = fig.add_subplot(len(examples), 2, 2 * i + 1)
        ax.triplot(win[:, 0], win[:, 1], mesh.faces[front], lw=0.3, color="k")
        ax.set_xlim(0, cam.width)
        ax.set_ylim(cam.height, 0)
        ax.set_aspect("equal")
        ax.set_title(f"{title}: {mesh.n_faces} triangles (front faces)", fontsize=9)
        ax = fig.add_subplot(len(examples), 2, 2 * i + 2)
        ax.imshow(img.rgb)
        ax.set_title("its render", fontsize=9)
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def _front_faces(mesh, cam) -> np.ndarray:
    from ..geometry.normals import face_normals
    from ..geometry.silhouette import facing

    V, F = mesh.vertices, mesh.faces
    return facing(V[F[:, 0]], face_normals(V, F), cam.eye_position) > 0


# ---------------------------------------------------------------------------------- report


def _fmt(v: Any, spec: str = ".3g") -> str:
    if isinstance(v, float):
        return f"{v:{spec}}" if math.isfinite(v) else "-"
    return "-" if v is None else str(v)


def write_report(out: Path, spec, rows, missing, charts: dict[str, Path]) -> Path:
    """Write ``out/report.md`` and return its path."""
    path = out / "report.md"
    atomic_write_bytes(path, render_report(rows, charts, out, spec.timeout_s, missing).encode())
    return path


def render_report(rows, charts: dict[str, Path], out: Path, timeout_s: float, missing=()) -> str:
    ok = [r for r in rows if r["status"] == "ok"]
    failed = [r for r in rows if r["status"] != "ok"]
    parts = ["# meshlight study: simplification and view-dependent silhouettes", ""]
    parts += [
        f"{len(ok)} rows measured, {len(failed)} failed, {len(missing)} not computed (each "
        f"row in a worker process under a {timeout_s:g} s limit).",
        "",
        f"- Scenes: the default scene's camera aimed at each mesh (target = bounding-box "
        f"centre, eye 4 bounding radii away, fovy 30 degrees), {SIZE} x {SIZE} px, Gouraud, "
        "area-weighted normals, the default headlight.",
        "- Hausdorff: two-sided, igl point-to-mesh distances of every vertex a face uses and "
        "of max(20000, 2 per face) area samples, % of the original's bounding-box diagonal. "
        "Normal deviation: the original's vertex normals against the simplified face normal "
        "at the closest point.",
        "- Image error: RMS colour difference (1/255) over pixels both cover; silhouette "
        "error: symmetric difference of the coverage masks over the outline length (px), "
        "against the original rendered in the same scene; for the sphere, against its exact "
        "outline (metrics.md).",
        f"- results.csv / results.json in `{out.name}` hold every row.",
        "",
        *(
            [
                f"**{len(missing)} rows are missing** (the study was interrupted): "
                f"`meshlight simplify --study {out} --resume` computes only those.",
                "",
            ]
            if missing
            else []
        ),
        "## Findings",
        "",
        *_sphere_finding(ok),
        "",
        *_scan_finding(ok),
        "",
        *_backend_finding(ok),
        "",
    ]
    failures = [f"- `{r['id']}`: {r['status']}: {r.get('error', '')}" for r in failed]
    parts += appendix(out, charts, _table(rows), failures)
    return "\n".join(parts)


def _sphere_finding(ok) -> list[str]:
    uni = sorted(_ok(ok, "uniform_sphere"), key=lambda r: r["faces"])
    ada = sorted(_ok(ok, "adaptive_sphere"), key=lambda r: r["faces"])
    lines = ["### Sphere: adaptive against uniform at 0.5 px", ""]
    first = next((r for r in uni if r["silhouette_max_px"] <= 0.5), None)
    best = next((r for r in ada if r["silhouette_max_px"] <= 0.5), None)
    if first is None or best is None:
        return lines + ["Not measured: no uniform or adaptive row reached 0.5 px."]
    return lines + [
        f"The first uniform level within 0.5 px (max) is level {first['level']}: "
        f"{first['faces']} triangles, {first['silhouette_max_px']:.3f} px max / "
        f"{first['silhouette_px']:.3f} px mean. Refining level {ADAPTIVE_BASE_LEVEL} near the "
        f"silhouette to {best['max_error_px']:g} px gives {best['faces']} triangles, "
        f"{best['silhouette_max_px']:.3f} px max / {best['silhouette_px']:.3f} px mean: "
        f"{first['faces'] / best['faces']:.2f}x fewer triangles."
    ]


def _scan_finding(ok) -> list[str]:
    lines = [f"### {REFINE_SCAN} at {REFINE_RATIO:.0%}, refined against the original", ""]
    scan = _ok(ok, "scan_silhouette")
    for method in _methods(scan):
        coarse = [
            r
            for r in scan
            if r["method"] == method
            and r["ratio"] == REFINE_RATIO
            and r.get("max_error_px") is None
        ]
        refined = [r for r in scan if r["method"] == method and r.get("max_error_px") is not None]
        if not coarse or not refined:
            continue
        c = coarse[0]
        passing = [
            r
            for r in refined
            if r["silhouette_px"] <= 0.5 * c["silhouette_px"]
            and r["faces"] <= 3 * c["faces"]
            and r["faces"] < r["input_faces"] / 4
        ]
        cells = ", ".join(
            f"{r['max_error_px']:g} px: {r['faces']} faces ({r['faces'] / c['faces']:.2f}x), "
            f"{r['silhouette_px']:.3f} px ({r['silhouette_px'] / c['silhouette_px'] - 1:+.0%})"
            for r in sorted(refined, key=lambda r: -r["max_error_px"])
        )
        bounds = ", ".join(f"{r['max_error_px']:g}" for r in passing)
        verdict = (
            "Meets the target (>= 50 % less error, <= 3x faces, < 1/4 of the original) at "
            f"{bounds} px"
            if passing
            else "Does not meet the target at any bound measured"
        )
        uniform = sorted(
            (r for r in scan if r["method"] == method and r.get("max_error_px") is None),
            key=lambda r: r["faces"],
        )
        same = _budget_comparison(min(refined, key=lambda r: abs(r["max_error_px"] - 0.5)), uniform)
        lines.append(
            f"- {method}: simplified {c['faces']} faces, {c['silhouette_px']:.3f} px; refined "
            f"{cells}. {verdict}.{same}"
        )
    return lines if len(lines) > 2 else lines + ["Not measured."]


def _budget_comparison(refined, uniform) -> str:
    """' At the same budget, ...': the refined row against simplifying directly to its face
    count (log-log interpolation between the simplified rows), or '' outside their range."""
    faces = [r["faces"] for r in uniform]
    if len(uniform) < 2 or not faces[0] <= refined["faces"] <= faces[-1]:
        return ""
    err = np.exp(
        np.interp(
            np.log(refined["faces"]),
            np.log(faces),
            np.log([r["silhouette_px"] for r in uniform]),
        )
    )
    better = "better" if refined["silhouette_px"] < err else "no better"
    return (
        f" At the same budget, simplifying directly to {refined['faces']} faces would give "
        f"about {err:.3f} px (interpolated): refining to {refined['max_error_px']:g} px "
        f"({refined['silhouette_px']:.3f} px) is {better} than spending the triangles evenly."
    )


def _backend_finding(ok) -> list[str]:
    lines = ["### Backends", ""]
    simp = _ok(ok, "simplify")
    if not simp:
        return lines + ["Not measured."]
    for source in sorted({r["mesh"] for r in simp}):
        sub = [r for r in simp if r["mesh"] == source]
        parts = []
        for method in _methods(sub):
            m = [r for r in sub if r["method"] == method]
            if m:
                parts.append(
                    f"{method} {np.median([r['seconds'] for r in m]) * 1e3:.0f} ms median, "
                    f"Hausdorff max {np.median([r['hausdorff_max_pct'] for r in m]):.2f} % median"
                )
        lines.append(f"- {source}: " + "; ".join(parts) + ".")
    return lines


def _table(rows) -> list[str]:
    cols = [
        ("id", "row"),
        ("mesh", "mesh"),
        ("method", "method"),
        ("ratio", "ratio"),
        ("level", "level"),
        ("max_error_px", "bound (px)"),
        ("faces", "faces"),
        ("seconds", "s"),
        ("hausdorff_max_pct", "H max %"),
        ("hausdorff_mean_pct", "H mean %"),
        ("normal_dev_mean_deg", "normal dev (deg)"),
        ("image_rms_255", "RMS (1/255)"),
        ("silhouette_px", "silhouette (px)"),
        ("silhouette_max_px", "silhouette max (px)"),
        ("status", "status"),
    ]
    lines = ["| " + " | ".join(c[1] for c in cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(k)) for k, _ in cols) + " |")
    return lines
