"""Matplotlib figures for the studies' charts: drawn on the Agg canvas (PNG files, never a
window), saved atomically, with log axes labelled in plain numbers."""

from __future__ import annotations

import io
import math
import os
import pickle
import signal
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..extras import require
from ..files import atomic_write_bytes
from ..renderer.tuning import available_cores


def figure(width_in: float = 11.0, height_in: float = 4.2):
    """A matplotlib Figure of width x height inches at 100 dpi, drawn off screen (Agg)."""
    require("matplotlib", "charts")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def save_png(fig, path: Path) -> Path:
    """Write fig to path as PNG, atomically; returns path."""
    atomic_write_bytes(path, png_bytes(fig))
    return path


def png_bytes(fig) -> bytes:
    """fig as PNG bytes."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


#: a chart to draw: (name, path, draw(fig) -> whether it had anything to show)
Chart = tuple[str, Path, Callable[[Any], bool]]


def draw_charts(charts: list[Chart]) -> dict[str, Path]:
    """Draw each chart on a new ``figure()`` and write the ones with something to show (in
    the list's order, atomically); returns name -> path of those.

    Where the machine has cores and ``os.fork``, the charts are drawn side by side: forked
    copies of this process (matplotlib already imported) draw a share each and send back
    the PNG bytes, and this one draws its own share and writes every file (a child writes
    nothing, so stopping it leaves no half-written file); charts are most of the wait from
    a study's last row to its report. A child that fails has its charts drawn here again
    (their errors are raised here). The PNG bytes are the same either way.
    """
    shares = _shares([_cost(name) for name, *_ in charts], _forks(len(charts)))
    children = [_fork(charts, share) for share in shares[1:]]
    try:
        pngs: dict[int, bytes | None] = {i: _draw(charts[i]) for i in shares[0]}
        for share, child in zip(shares[1:], children, strict=True):
            got = _collect(child)
            for i in share:
                pngs[i] = got[i] if got is not None and i in got else _draw(charts[i])
    finally:
        for pid, conn in children:  # (after a Ctrl-C here: the children go too)
            conn.close()
            _reap(pid)
    out = {}
    for i, (name, path, _) in enumerate(charts):
        if pngs[i] is not None:
            out[name] = atomic_write_bytes(path, pngs[i])
    return out


def colormap_lut(name: str) -> list[int]:
    """A matplotlib colormap as a PIL palette: 256 x (R, G, B) bytes, flattened (768 ints)."""
    require("matplotlib", "charts")
    import numpy as np
    from matplotlib import colormaps

    rgb = colormaps[name](np.arange(256))[:, :3]
    return np.round(255 * rgb).astype(np.uint8).ravel().tolist()


def plain_log_ticks(axis) -> None:
    """Log-axis tick labels as plain numbers (5, 10, 20 ms), not powers of ten."""
    require("matplotlib", "charts")
    from matplotlib.ticker import FuncFormatter, LogLocator

    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0, 7.0)))
    axis.set_major_formatter(fmt)
    axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))


def log_axes(ax) -> None:
    """Log scales on both axes (call after plotting), labelled in plain numbers; minor ticks
    labelled too (all, or 2, 3, 5, or 2, 5) where an axis spans too few decades to read
    otherwise."""
    require("matplotlib", "charts")
    from matplotlib.ticker import FuncFormatter, NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        axis.set_major_formatter(FuncFormatter(lambda x, _: f"{x:g}"))
        decades = math.log10(hi / lo) if lo > 0 and hi > lo else math.inf
        subs = (
            tuple(range(2, 10))
            if decades < 0.6
            else (2, 3, 5)
            if decades < 1.2
            else (2, 5)
            if decades < 2.2
            else ()
        )
        if subs:
            axis.set_minor_formatter(FuncFormatter(lambda x, _, subs=subs: _minor_label(x, subs)))
        else:
            axis.set_minor_formatter(NullFormatter())


def _minor_label(x: float, subs) -> str:
    mantissa = round(x / 10 ** math.floor(math.log10(x)), 6) if x > 0 else 0
    return f"{x:g}" if mantissa in subs else ""


#: a chart's drawing time relative to the others' (to share them out evenly), by its name's end
_COSTS = {"contact_sheet": 1.4, "convergence": 0.6, "pareto": 0.6, "sbc": 0.45, "silhouette": 0.35}


def _cost(name: str) -> float:
    return next((c for k, c in _COSTS.items() if name.endswith(k)), 1.0)


def _forks(n: int) -> int:
    """How many processes draw ``n`` charts: one per core, and only this one where there is
    no ``os.fork`` or this process runs other threads (a fork copies none of them, and
    whatever lock one held would stay held in the copy)."""
    if not hasattr(os, "fork") or threading.active_count() > 1:
        return 1
    return max(1, min(available_cores(), n))


def _shares(costs: list[float], k: int) -> list[list[int]]:
    """The indices of ``costs`` in ``k`` shares of about equal sums (the costliest first, each
    to the lightest share), each share in index order."""
    shares: list[list[int]] = [[] for _ in range(k)]
    sums = [0.0] * k
    for i in sorted(range(len(costs)), key=lambda i: -costs[i]):
        j = sums.index(min(sums))
        shares[j].append(i)
        sums[j] += costs[i]
    return [sorted(s) for s in shares if s] or [[]]


def _draw(chart: Chart) -> bytes | None:
    """The chart's PNG bytes, None when it had nothing to show."""
    _, _, draw = chart
    fig = figure()
    return png_bytes(fig) if draw(fig) else None


def _fork(charts: list[Chart], share: list[int]):
    """(pid, pipe to read): a forked copy of this process drawing the charts of ``share``;
    it sends {index: PNG bytes or None} (pickled) and leaves without running this
    process's clean-ups; it ignores Ctrl-C (the parent stops it)."""
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            os.close(r)
            data = pickle.dumps({i: _draw(charts[i]) for i in share})
            with os.fdopen(w, "wb") as pipe:
                pipe.write(data)
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    return pid, os.fdopen(r, "rb")


def _collect(child) -> dict[int, bytes | None] | None:
    """What a forked child sent, None if it failed (it sent nothing whole)."""
    _, pipe = child
    try:
        return pickle.loads(pipe.read())
    except Exception:  # (a child that died: its charts are drawn again here)
        return None


def _reap(pid: int) -> None:
    """Stop a forked child (done or not) and wait for it."""
    try:
        os.kill(pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    os.waitpid(pid, 0)
