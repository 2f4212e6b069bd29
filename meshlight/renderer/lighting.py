"""OpenGL's fixed-function lighting equation (GL 2.1 spec 2.14.1), vectorised over points.

Everything is in eye space (the eye at the origin looking down -z)::

    c = e_m + a_m a_s + sum_i att_i spot_i (a_m a_i + (n . l_i)+ d_m d_i
                                            + f_i (n . h_i)+^shininess s_m s_i)

clamped to [0, 1] per channel (fog comes after, in ``fog.py``). See gl-lighting.md. How
each light reaches a point (l_i, att_i spot_i) is its kind's business (``lights.py``); the
equation here only sums the terms, so it never asks which kind a light is.

The material may differ from point to point (a ``SurfaceMaterial`` with (k, 3) terms and
(k,) shininess: several objects, back materials, vertex colours), so one call lights points
of different materials; with one material (a scene ``Material`` or a uniform
``SurfaceMaterial``) the work per light is that of the plain equation.

Note for the rasterizer: ``light`` never flips normals. Two-sided lighting
(``light_model.two_side``) is the caller's job: negate the normals of back-facing points
before calling (one-sided lighting lights back faces with +n, as OpenGL does).
"""

from __future__ import annotations

import bisect
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import MeshlightError
from ..mesh import frozen
from ..scene import LightModel, Material
from ..vocabulary import REFLECTIONS
from .lights import EyeLights, Incidence, Surface, dot, power_inplace, rowdot
from .materials import TERMS, IdentityMemo, MaterialIndex, MaterialRuns, SurfaceMaterial


def light(
    points_eye: np.ndarray,
    normals_eye: np.ndarray,
    lights: EyeLights,
    material: Material | SurfaceMaterial | MaterialIndex | MaterialRuns,
    light_model: LightModel,
    reflection: str = "blinn-phong",
    visibility: np.ndarray | None = None,
    jitter: np.ndarray | None = None,
    separate_specular: bool = False,
    chunk: int | None = None,
    empty: Callable[[tuple[int, int], np.dtype], np.ndarray] = np.empty,
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Lit colours (k, 3) in [0, 1] of k points with unit normals, all in eye space.

    ``separate_specular`` (GL_SEPARATE_SPECULAR_COLOR): the specular terms are left out of
    the colour and returned apart, each clamped on its own: (primary, secondary), both
    (k, 3) in [0, 1]; the caller adds them per fragment (and clamps the sum).

    material: one ``Material`` for all points, or a ``SurfaceMaterial`` whose terms are (3,)
    or (k, 3) (shininess () or (k,)), one row per point, or a ``MaterialIndex`` (per-material
    tables and each point's row: products per material, gathered), or ``MaterialRuns``: the
    points in runs of one material each, in any order (a block of the points lit at once,
    the terms its runs share as scalars, the others repeated run by run: no gather, the
    cheapest form for many points in few runs).

    points_eye, normals_eye: (k, 3) float32 or float64 (the result has their dtype;
    float64 for other inputs), any memory layout (column-major is the fastest). The result
    is column-major. ``reflection`` "blinn-phong" uses (n . h)+ with the half
    vector h = normalise(l + v) (OpenGL); "phong" uses (r . v)+ with r = 2 (n . l) n - l.
    v = (0, 0, 1) for the infinite viewer, normalise(-p) with ``light_model.local_viewer``.
    Only lights are looped over; the work per light is a handful of (k,) passes.

    ``visibility`` (k, L) in [0, 1], one column per light of ``lights`` (None: every light
    reaches every point): how much of light i reaches point j (0 in its shadow, between 0
    and 1 under percentage-closer filtering or an area light). It multiplies the light's
    diffuse and specular terms, never its ambient term: in shadow a light gives only its
    ambient term (OpenGL has no shadows; this is what a shadow-mapping fragment shader
    does with the fixed-function equation).
    jitter: (k, 2) in [0, 1) or None: where each point samples the strata of area lights
    (``lights.Surface``).
    ``chunk``: the points are lit in blocks of at most this many (None: each run in one
    block), each block's colours written into the result: a speed knob only
    (``Tuning.light_chunk``), the equation is elementwise, so every bit is the same.
    ``empty(shape, dtype)``: where the result's memory comes from (C-contiguous arrays,
    uninitialised; e.g. a ``Renderer``'s pooled ``empty``).
    """
    if reflection not in REFLECTIONS:
        raise MeshlightError(f"reflection must be one of {REFLECTIONS}, got {reflection!r}")
    p = np.asarray(points_eye)
    nrm = np.asarray(normals_eye)
    dt = np.result_type(p, nrm)
    dt = dt if dt in (np.float32, np.float64) else np.dtype(np.float64)
    p = p.astype(dt, copy=False)
    nrm = nrm.astype(dt, copy=False)
    if p.ndim != 2 or p.shape[1] != 3 or nrm.shape != p.shape:
        raise MeshlightError(
            f"light: points_eye and normals_eye must both be (k, 3), got {p.shape}, {nrm.shape}"
        )
    k = len(p)
    if visibility is not None:
        visibility = _visibility(visibility, k, len(lights), dt)
    phong = reflection == "phong"

    # column-major: one contiguous column per channel. Pooled memory (``empty``) is mapped
    # already: fresh pages of a frame's colours cost a page fault per 4 kB
    out = empty((3, k), dt).T
    secondary = out
    if separate_specular:
        secondary = empty((3, k), dt).T
        secondary.fill(0.0)

    # the points lit block by block on views of the points and of the output (the equation
    # is elementwise, so a point's colour is the same bit for bit in any block or run): a
    # light's geometry once per block, its material terms once per block. Blocks keep the
    # temporaries small: a whole frame's come as fresh pages each call
    # (Tuning.light_chunk). Each EyeLight is made once, not once a block.
    source, lights = lights, list(lights)
    step = max(1, k if chunk is None else chunk)
    if isinstance(material, MaterialRuns):
        runs = material.resolved(k)  # (checked even when there are no points)
        blocks = []
        if k:
            colours = _colours(source, lights, light_model)
            blocks = _RunTerms.of(runs, colours, dt.type).blocks(k, step, empty)
    else:
        terms = _terms_of(_material(material, k), lights, light_model, dt.type)
        blocks = _pieces(terms, k, step)
    for block, pieces in blocks:
        # checked block by block: no (k, 3) boolean temporaries (fresh pages each call)
        if not (_finite(p[block]) and _finite(nrm[block])):
            raise MeshlightError(
                "light: points_eye / normals_eye contain NaN or inf (eye space is float32: "
                "is the scene far smaller than 1e-18 or larger than 1e15 units?)"
            )
        part = Surface(p[block], nrm[block], None if jitter is None else jitter[block])
        _light_block(
            part,
            lights,
            pieces,
            phong,
            None if visibility is None else visibility[block],
            _viewer(part, light_model.local_viewer, phong),
            out[block],
            secondary[block],
        )
        # clamped while the block is in the cache
        np.clip(out[block], 0.0, 1.0, out=out[block])
        if separate_specular:
            np.clip(secondary[block], 0.0, 1.0, out=secondary[block])
    if separate_specular:
        return out, secondary
    return out


def _finite(a: np.ndarray) -> bool:
    """Whether every element of ``a`` (k, 3) is finite. A broadcast of one row (stride 0:
    points the kernel ignores) is checked by its row: NumPy would walk it 3 elements at a
    time."""
    if a.strides[0] == 0:
        a = a[:1]
    return bool(np.isfinite(a).all())


def _pieces(terms: _Terms, k: int, step: int):
    """The k points of one run (its ``terms``) in blocks of ``step`` (the last may be
    shorter): [(block, [(slice of the block's points, their terms)]), ...]."""
    blocks = []
    for a in range(0, k, step):
        n = min(step, k - a)
        blocks.append((slice(a, a + n), [(slice(0, n), terms if n == k else terms.part(a, n))]))
    return blocks


def _viewer(surface: Surface, local_viewer: bool, phong: bool):
    """(v, n . v) of the surface's points: v (k, 3) unit vectors from the point to a local
    viewer (0 at the eye itself), n . v (k,) for Phong reflection only; (None, None) for
    the infinite viewer."""
    if not local_viewer:
        return None, None
    v = -surface.points
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.sqrt(rowdot(v, v))
    inv[~np.isfinite(inv)] = 0.0
    v *= inv[:, None]
    return v, rowdot(surface.normals, v) if phong else None


@dataclass(frozen=True)
class _Terms:
    """A material's terms as the equation adds them to its points, each a triple of
    channels (scalars of the points' float type, (k,) columns of it, or ``_ByRun`` one
    scalar per run of a block): ``base`` the emission plus the scene ambient term,
    ``lights`` per light (ambient, diffuse, specular, where): specular None where it is 0
    (no specular term at all), where (k,) bool the points that have a specular term when
    only some do (None: all), and ``shininess`` (a float, (k,) one per point, or a
    ``_ByRun``)."""

    base: list
    lights: list[tuple[list, list, list | None, np.ndarray | None]]
    shininess: float | np.ndarray

    def part(self, start: int, n: int) -> _Terms:
        """The terms of the run's points start .. start + n: per-point columns cut to
        them, scalars kept."""
        rows = slice(start, start + n)

        def cut(x):
            return x[rows] if isinstance(x, np.ndarray) else x

        def cut3(xs):
            return None if xs is None else [cut(x) for x in xs]

        return _Terms(
            base=cut3(self.base),
            lights=[(cut3(a), cut3(d), cut3(s), cut(w)) for a, d, s, w in self.lights],
            shininess=cut(self.shininess),
        )


@dataclass(frozen=True, eq=False)
class _RunTerms:
    """The terms of k points in r runs of uniform materials (``MaterialRuns``), as the
    kernel's blocks take them. Their C = 3 + 9 L + 1 columns: the base (3), per light the
    ambient, diffuse and specular products (3 each), rounded to the float type once per
    material, and the shininess (``_material_terms``).

    ``table`` (D, C) the columns per material, ``specular`` (D, L) bool whether it has
    light i's specular term at all, ``shininess`` (D,) float64; ``rows`` (r,) each run's
    material; ``scalars`` (C,) a column's value where every material with points has the
    same (a scalar of the float type; the shininess a float), else None; ``varying``
    (v, r) the distinct other columns run by run, ``varying_at`` [(column, its row of
    ``varying``), ...] for the columns that are None in ``scalars``;
    ``has_specular`` (L,) which materials with points have light i's specular term:
    "all", "some" or "none"; ``ends`` (r,) int64 where each run ends and ``counts`` (r,)
    its points; ``merged``: whether a block of several runs is lit as one piece (float32
    points, or one shininess: see ``blocks``)."""

    table: np.ndarray
    specular: np.ndarray
    shininess: np.ndarray
    rows: np.ndarray
    scalars: list
    varying: np.ndarray
    varying_at: tuple[tuple[int, int], ...]
    has_specular: list[str]
    ends: np.ndarray
    counts: np.ndarray
    merged: bool

    @classmethod
    def of(cls, runs, colours: tuple, t) -> _RunTerms:
        """Of ``MaterialRuns.resolved`` runs (surfaces, rows, counts) of k > 0 points, lit
        by lights of ``colours`` (``_colours``: theirs and the scene ambient), in the float
        type t."""
        surfaces, rows, counts = runs
        table, specular, shininess = _material_terms(surfaces, *colours, t)
        used = np.bincount(rows, weights=counts, minlength=len(surfaces)) > 0
        scalars, varying_at, by_material, has_specular = _layout(
            surfaces, *colours, t, used.tobytes()
        )
        varying = np.take(by_material, rows, axis=1)
        one = scalars[-1] is not None
        return cls(
            table,
            specular,
            shininess,
            rows,
            scalars,
            varying,
            varying_at,
            has_specular,
            np.cumsum(counts),
            counts,
            one or t is np.float32,
        )

    def blocks(self, k: int, step: int, empty):
        """The k points in blocks of ``step`` as ``_pieces`` gives them (those with columns
        over their points made as the kernel takes them, the others at once): a
        block inside one run one piece of its scalars; a block of several runs one piece,
        its terms scalars where the runs share them and, where they differ, each run's
        values applied run by run (``_ByRun``, up to ``BY_RUN`` runs) or written out as
        columns over its points (the same values as the runs': every point gets the same
        operations), in memory from ``empty``. With float64 points and shininesses that
        differ, a piece per run instead: NumPy's float64 power by a scalar exponent has
        code of its own for some exponents (2, 0.5, ...), so an exponent per point might
        round otherwise."""
        # (Python ints and bisect: a few runs a block, so NumPy's calls on their short
        # slices cost more than the arithmetic)
        ends = self.ends.tolist()
        starts = (self.ends - self.counts).tolist()
        points = "some" in self.has_specular  # (a mask of the points with the term)
        planned = []
        for a in range(0, k, step):
            b = min(a + step, k)
            i0, i1 = bisect.bisect_right(ends, a), bisect.bisect_left(starts, b)
            # where the block's runs meet, from its start (their own starts and ends cut to
            # the block): piece j of run i0 + j is cuts[j] .. cuts[j + 1]
            cuts = [0, *(e - a for e in ends[i0 : i1 - 1]), b - a]
            pieces = None  # (a block with arrays over its points: made when it is taken)
            if i1 - i0 == 1 or not self.merged:
                pieces = [
                    (slice(x, y), self._run(i))
                    for i, x, y in zip(range(i0, i1), cuts[:-1], cuts[1:], strict=True)
                    if x < y
                ]
            elif not (points or (self.varying_at and i1 - i0 > BY_RUN)):
                pieces = [(slice(0, b - a), self._block(i0, i1, cuts, empty))]
            planned.append((a, b, i0, i1, cuts, pieces))
        # the blocks' terms made at once, before the kernel's passes over the points evict
        # this code and its data from the caches (made between two blocks' passes, a block
        # of a few runs took 33 us in a 512^2 16-sphere frame; at once, the frame's light()
        # took 49 us less); only those with arrays over the points (columns, a mask) as the
        # kernel takes them, so one block's are released before the next's are made
        for a, b, i0, i1, cuts, pieces in planned:
            if pieces is None:
                pieces = [(slice(0, b - a), self._block(i0, i1, cuts, empty))]
            yield slice(a, b), pieces

    def _run(self, i: int) -> _Terms:
        """The terms of run i, scalars."""
        m = int(self.rows[i])
        v = self.table[m]
        lights = []
        for n, j in enumerate(range(3, len(v) - 1, 9)):
            spe = list(v[j + 6 : j + 9]) if self.specular[m, n] else None
            lights.append((list(v[j : j + 3]), list(v[j + 3 : j + 6]), spe, None))
        return _Terms(list(v[:3]), lights, float(self.shininess[m]))

    def _block(self, i0: int, i1: int, cuts: list[int], empty) -> _Terms:
        """The terms of a block of the runs i0 .. i1 - 1, run i0 + j over its points
        ``cuts[j]`` .. ``cuts[j + 1]``: the terms the runs differ in as ``_ByRun`` scalars
        up to ``BY_RUN`` runs, else as columns over the points (``_over_runs``)."""
        cols = list(self.scalars)
        lengths = None
        if self.varying_at:
            if i1 - i0 <= BY_RUN:
                keep = [j for j in range(i1 - i0) if cuts[j] < cuts[j + 1]]
                slices = [slice(cuts[j], cuts[j + 1]) for j in keep]
                rows = [list(row) for row in self.varying[:, i0:i1]]
                if len(keep) < i1 - i0:  # (runs without points: none of the rasterizer's)
                    rows = [[row[j] for j in keep] for row in rows]
                for c, j in self.varying_at:
                    cols[c] = _ByRun(rows[j], slices)
            else:
                lengths = np.diff(cuts)
                columns = _over_runs(self.varying[:, i0:i1], lengths, empty)
                for c, j in self.varying_at:
                    cols[c] = columns[j]
        lights = []
        for i, j in enumerate(range(3, len(cols) - 1, 9)):
            where = spe = None
            if self.has_specular[i] == "some":
                has = np.take(self.specular[:, i], self.rows[i0:i1])
                where = np.repeat(has, np.diff(cuts) if lengths is None else lengths)
            if self.has_specular[i] != "none":
                spe = cols[j + 6 : j + 9]
            lights.append((cols[j : j + 3], cols[j + 3 : j + 6], spe, where))
        return _Terms(cols[:3], lights, cols[-1])


def _colours(source, lights, light_model: LightModel) -> tuple[tuple, tuple]:
    """(colours, ambient) as ``_material_terms`` takes them: each light's (ambient,
    diffuse, specular) RGB and the scene ambient RGB, tuples of floats. Of a frame's shared
    read-only lights (``eye_space_lights``) and the scene's light model found again by
    their identity (``source``: the lights as ``light`` was given them; ``frozen``: a
    read-only view of writeable memory could change under the kept colours)."""
    shared = isinstance(source, EyeLights) and all(
        frozen(a) for a in (source.ambient, source.diffuse, source.specular)
    )
    if shared:
        hit = _COLOURS.get(source, light_model)
        if hit is not None:
            return hit
    colours = tuple(
        (tuple(li.ambient.tolist()), tuple(li.diffuse.tolist()), tuple(li.specular.tolist()))
        for li in lights
    )
    out = (colours, tuple(float(x) for x in light_model.ambient[:3]))
    if shared:
        _COLOURS.put(source, light_model, out)
    return out


_COLOURS = IdentityMemo()  # (EyeLights, LightModel) -> their ``_colours``


@functools.lru_cache(maxsize=64)
def _material_terms(
    surfaces: tuple[SurfaceMaterial, ...], colours: tuple, ambient: tuple, t
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``_RunTerms`` columns of the uniform ``surfaces`` (D,) lit by lights of colours
    ``colours`` ((ambient, diffuse, specular) RGB per light) under the scene ambient
    ``ambient``: (D, C) of the float type t, whether each has each light's specular
    term (D, L) bool, and the shininess (D,) float64; made once per palette and lights."""
    tables, shininess = _surface_tables(surfaces)
    a_m = tables["ambient"]
    columns = [tables["emission"] + a_m * np.asarray(ambient)]
    specular = []
    for amb, dif, spe in colours:
        s = tables["specular"] * np.asarray(spe)
        columns += [a_m * np.asarray(amb), tables["diffuse"] * np.asarray(dif), s]
        specular.append(s.any(axis=1))
    columns.append(shininess[:, None])
    table = np.concatenate(columns, axis=1).astype(t)
    has = np.array(specular, dtype=bool).reshape(len(colours), len(surfaces)).T
    for x in (table, has):
        x.flags.writeable = False
    return table, has, shininess


@functools.lru_cache(maxsize=64)
def _layout(
    surfaces: tuple[SurfaceMaterial, ...], colours: tuple, ambient: tuple, t, used: bytes
) -> tuple[list, tuple[tuple[int, int], ...], np.ndarray, list[str]]:
    """How ``_RunTerms`` holds the columns of ``_material_terms`` when the materials
    ``used`` ((D,) bool as bytes) have points: (scalars, varying_at, the rows of
    ``varying`` material by material (v, D), has_specular), see ``_RunTerms``; made once
    per palette, lights and materials in view (shared: read, never changed)."""
    table, specular, shininess = _material_terms(surfaces, colours, ambient, t)
    used = np.frombuffer(used, dtype=bool)
    first = int(np.argmax(used))  # the first material with points
    # compared bit for bit (as unsigned integers: -0.0 is not 0.0 here)
    bits = table[used].view(f"u{table.itemsize}")
    shared = (bits == bits[:1]).all(axis=0).tolist()
    # a column the materials share: a scalar of the float type (the shininess a float)
    scalars = [x if same else None for x, same in zip(list(table[first]), shared, strict=True)]
    if shared[-1]:
        scalars[-1] = float(shininess[first])
    # the other columns, those equal in every material with points once (two lights of one
    # diffuse colour: one column of d_m d_i for both)
    distinct: dict[bytes, int] = {}  # a column's bits -> its row of ``varying``
    row = [
        -1 if same else distinct.setdefault(bits[:, c].tobytes(), len(distinct))
        for c, same in enumerate(shared)
    ]
    firsts = [row.index(j) for j in range(len(distinct))]
    by_material = np.ascontiguousarray(table[:, firsts].T)
    by_material.flags.writeable = False
    varying_at = tuple((c, j) for c, j in enumerate(row) if j >= 0)
    has_specular = ["all" if x.all() else "some" if x.any() else "none" for x in specular[used].T]
    return scalars, varying_at, by_material, has_specular


def _over_runs(values: np.ndarray, lengths: np.ndarray, empty) -> np.ndarray:
    """(v, n) each run's values ``values`` (v, p) over its points, ``lengths`` (p,) of them
    (n in all): np.repeat's result, in memory from ``empty``. (np.repeat's own (v, n)
    results come as fresh pages every block once glibc has trimmed the heap: 1300 page
    faults a 512^2 frame of 16 objects.) Up to ``SLICED_RUNS`` runs a row, run by run, a
    slice assignment of about 1.7 us each (all rows at once); more, row by row, np.repeat
    (about 0.5 ns a point: 16 us a row of a 32 k block) copied in: a block of 118 runs of
    a 512^2 16-sphere frame 280 -> 50 us (3 rows)."""
    n = int(lengths.sum())
    out = empty((len(values), n), values.dtype)
    if len(lengths) <= SLICED_RUNS * len(values):
        ends = np.cumsum(lengths).tolist()
        for i, (e, m) in enumerate(zip(ends, lengths.tolist(), strict=True)):
            out[:, e - m : e] = values[:, i : i + 1]
        return out
    for row, v in zip(out, values, strict=True):
        row[...] = np.repeat(v, lengths)  # (a row's temporary: reused by the heap)
    return out


SLICED_RUNS = 4
"""Runs per row of values in a block of the lighting kernel up to which ``_over_runs``
writes them run by run: at 32 k points, 3 rows, 12 runs cost 53 us sliced and 50 us
repeated, 8 runs 43 and 48 us (1 row: 5 runs 25 and 23 us)."""

BY_RUN = 16
"""Runs in a block of the lighting kernel up to which the terms they differ in are applied
run by run (``_ByRun``: an operation per run and use, about 1.3 us each) rather than written
out as columns over the block's points (``_over_runs``: 80-120 us a block of 32 k points
and three columns in a frame, whose columns then are read again)."""


@dataclass(frozen=True, eq=False)
class _ByRun:
    """A term of a block of runs that differs between them: ``values`` one scalar of the
    kernel's float type per run, over the block's points ``slices`` (slices of the block,
    in order, covering it). The kernel's operations with it (``_times``, ``_plus``,
    ``_add_to``, ``_fill``) are those with a column of these values, run by run: the same
    elementwise operations on the same numbers, so the same bits."""

    values: list
    slices: list[slice]

    @property
    def dtype(self) -> np.dtype:
        return self.values[0].dtype

    def stretches(self) -> list[tuple[slice, float]]:
        """[(slice, value), ...] (``lights.power_inplace``'s exponents by stretch)."""
        return list(zip(self.slices, self.values, strict=True))


def _times(x: np.ndarray, y, out: np.ndarray | None = None) -> np.ndarray:
    """x * y (into ``out``, or a new array) of x (n,) and y a scalar, (n,) or ``_ByRun``."""
    if not isinstance(y, _ByRun):
        return np.multiply(x, y, out=out)
    out = np.empty_like(x) if out is None else out
    # (here and below, run by run: ``out`` given by position, the in-place operators'
    # assignment back skipped: 0.9 instead of 1.1 us a run)
    for s, v in zip(y.slices, y.values, strict=True):
        np.multiply(x[s], v, out[s])
    return out


def _plus(x, y):
    """x + y of scalars, (n,) arrays or ``_ByRun`` terms (a ``_ByRun`` with a scalar or
    another one: a ``_ByRun``; with an array: an array)."""
    if not isinstance(x, _ByRun):
        if not isinstance(y, _ByRun):
            return x + y
        x, y = y, x  # (a sum is the same bits either way round)
    if isinstance(y, _ByRun):
        return _ByRun([a + b for a, b in zip(x.values, y.values, strict=True)], x.slices)
    if not isinstance(y, np.ndarray):
        return _ByRun([a + y for a in x.values], x.slices)
    out = np.empty_like(y)
    for s, v in zip(x.slices, x.values, strict=True):
        np.add(y[s], v, out[s])
    return out


def _add_to(o: np.ndarray, y) -> None:
    """o += y for y a scalar, an array like o or a ``_ByRun``."""
    if not isinstance(y, _ByRun):
        o += y
        return
    for s, v in zip(y.slices, y.values, strict=True):
        part = o[s]
        np.add(part, v, part)


def _fill(o: np.ndarray, y) -> None:
    """o[...] = y for y a scalar, an array like o or a ``_ByRun``."""
    if not isinstance(y, _ByRun):
        o[...] = y
        return
    for s, v in zip(y.slices, y.values, strict=True):
        o[s] = v


def _terms_of(m: SurfaceMaterial | MaterialIndex, lights, light_model: LightModel, t) -> _Terms:
    """The ``_Terms`` of one material: terms (3,), or one row per point, or per material
    with an index (``MaterialIndex``)."""
    index = m.index if isinstance(m, MaterialIndex) else None
    a_m, d_m, s_m = m.ambient, m.diffuse, m.specular
    shininess = float(m.shininess) if m.shininess.ndim == 0 else m.shininess
    if index is not None:
        shininess = np.take(shininess, index)
    base = _channels(m.emission + a_m * np.asarray(light_model.ambient[:3]), t, index)
    per_light = []
    for li in lights:
        spe = s_m * li.specular
        per_light.append(
            (
                _channels(a_m * li.ambient, t, index),
                _channels(d_m * li.diffuse, t, index),
                _channels(spe, t, index) if bool(spe.any()) else None,
                None,
            )
        )
    return _Terms(base, per_light, shininess)


def _light_block(
    surface: Surface,
    lights,
    pieces: list[tuple[slice, _Terms]],
    phong,
    visibility,
    viewer,
    out,
    secondary,
) -> None:
    """The equation, unclamped, for the points of ``surface`` in runs of one material each
    (``pieces``: a slice of the points and its material's ``terms``): into ``out`` (k, 3)
    (and the specular terms into ``secondary``, which is ``out`` itself for a single
    colour). ``visibility`` (k, L) or None; ``viewer`` (v, n . v) of a local viewer
    (``light``), or (None, None). How each light reaches the points (n . l, the half
    vector's base) is worked out once for all the pieces."""
    nrm = surface.normals
    v, n_dot_v = viewer
    if not lights:
        for r, terms in pieces:
            for ch in range(3):
                _fill(out[r, ch], terms.base[ch])

    for i, li in enumerate(lights):
        inc = li.reach(surface)
        factor = inc.factor  # attenuation x spot factor (k,), None for 1
        n_dot_l = inc.n_dot_l
        base = lit = None
        if any(terms.lights[i][2] is not None for _, terms in pieces):
            # before n . l is clamped: f_i = 1 iff n . l > 0
            base, lit = _specular_base(nrm, inc, v, n_dot_v, phong)
        np.maximum(n_dot_l, 0.0, out=n_dot_l)
        if factor is not None:
            n_dot_l *= factor
        seen = None if visibility is None else visibility[:, i]
        if seen is not None:
            n_dot_l *= seen
        for r, terms in pieces:
            amb, dif, spe, where = terms.lights[i]
            f = None if factor is None else factor[r]
            spec = None
            if spe is not None:
                spec = _shine(base[r], lit[r], terms.shininess)
                if f is not None:
                    spec *= f
                if seen is not None:
                    spec *= seen[r]
            # out += factor amb + (n . l)+ factor dif + spec factor spe, channel by channel
            nl = n_dot_l[r]
            for ch in range(3):
                o = out[r, ch]
                a = amb[ch] if f is None else _times(f, amb[ch])
                if i == 0 and _same_type(o.dtype, terms.base[ch], amb[ch], dif[ch]):
                    # the first light: (n . l)+ dif + (base + factor amb), the same sums
                    # without the base written out first (two passes a channel fewer)
                    _times(nl, dif[ch], out=o)
                    _add_to(o, _plus(terms.base[ch], a))
                else:
                    if i == 0:
                        _fill(o, terms.base[ch])
                    _add_to(o, a)
                    _add_to(o, _times(nl, dif[ch]))
                if spec is not None:
                    s = secondary[r, ch]
                    if where is None:
                        _add_to(s, _times(spec, spe[ch]))
                    else:  # only the points whose material has the term
                        np.add(s, _times(spec, spe[ch]), out=s, where=where)


def _same_type(dt: np.dtype, *values) -> bool:
    """Whether every value (a NumPy scalar or array) is of type ``dt`` (so sums of them
    round as the kernel's in-place sums do)."""
    return all(getattr(x, "dtype", None) == dt for x in values)


def _visibility(visibility, k: int, n_lights: int, dt) -> np.ndarray:
    """visibility as a (k, L) array of dtype dt, column-major, checked."""
    vis = np.asarray(visibility)
    if vis.shape != (k, n_lights):
        raise MeshlightError(
            f"light: visibility must be (k, L) = ({k}, {n_lights}), got {vis.shape}"
        )
    vis = np.asfortranarray(vis, dtype=dt)
    if not ((vis >= 0.0) & (vis <= 1.0)).all():
        raise MeshlightError("light: visibility must lie in [0, 1] (NaN is not allowed)")
    return vis


def _material(
    material: Material | SurfaceMaterial | MaterialIndex, k: int
) -> SurfaceMaterial | MaterialIndex:
    """The one material of k points (a ``SurfaceMaterial`` of a scene ``Material``), its
    shapes checked against k."""
    if isinstance(material, Material):
        return SurfaceMaterial.of(material)
    if isinstance(material, MaterialIndex):
        d = len(material.shininess)
        shapes = [
            getattr(material, t).shape for t in ("ambient", "diffuse", "specular", "emission")
        ]
        if material.index.shape != (k,) or shapes != [(d, 3)] * 4:
            raise MeshlightError(
                f"light: a MaterialIndex of {k} points needs index ({k},) and (D, 3) tables, "
                f"got {material.index.shape} and {shapes}"
            )
        return material
    if not isinstance(material, SurfaceMaterial):
        raise MeshlightError(
            "light: material must be a Material, a SurfaceMaterial, a MaterialIndex or "
            f"MaterialRuns, got {type(material).__name__}"
        )
    for name in ("ambient", "diffuse", "specular", "emission", "shininess"):
        a = getattr(material, name)
        want = ((), (k,)) if name == "shininess" else ((3,), (k, 3))
        if a.shape not in want:
            raise MeshlightError(
                f"light: material.{name} must have shape {want[0]} or {want[1]} for {k} "
                f"points, got {a.shape}"
            )
    return material


@functools.lru_cache(maxsize=64)
def _surface_tables(
    surfaces: tuple[SurfaceMaterial, ...],
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The uniform ``surfaces`` (D,) as a (D, 3) table per colour term and their shininess
    (D,), read-only; made once per palette (its surfaces are made once per material)."""
    tables = {name: np.array([getattr(m, name) for m in surfaces]) for name in TERMS}
    shininess = np.array([float(m.shininess) for m in surfaces])
    for x in (*tables.values(), shininess):
        x.flags.writeable = False
    return tables, shininess


def _channels(x: np.ndarray, t, index: np.ndarray | None) -> list:
    """The three channels of colours ``x`` in the type ``t``: scalars of a colour (3,),
    columns (k,) of colours (k, 3) one per point, or with ``index`` (k,) of colours (D, 3)
    one per material, each point's row gathered (rounded to ``t`` first, per material: the
    same values as rounding each point's; a channel equal in every material: its scalar)."""
    if index is None:
        return [_channel(x, ch, t) for ch in range(3)]
    x = x.astype(t)
    # a channel the materials share (often: default ambient, no emission) stays a scalar
    same = (x == x[:1]).all(axis=0)
    return [x[0, ch] if same[ch] else np.take(x[:, ch], index) for ch in range(3)]


def _channel(x: np.ndarray, ch: int, t):
    """Channel ``ch`` of a colour (3,) as a scalar of type ``t``, or of colours (k, 3) as a
    (k,) column of that type."""
    return t(x[ch]) if x.ndim == 1 else x[:, ch].astype(t)


def _specular_base(nrm, inc: Incidence, v, n_dot_v, phong: bool):
    """(base, lit) of one light's specular term: base (k,) (n . h)+ (Blinn) or (r . v)+
    (Phong), lit (k,) bool n . l > 0 (f_i); ``_shine`` raises base to a shininess.

    inc: how the light reaches the points (``to_light`` per point, or one ``direction``);
    v (k, 3) unit vectors to a local viewer, or None for the infinite one (0, 0, 1), with
    n_dot_v (k,) given for Phong. May overwrite inc.to_light (the caller is done with it).
    """
    dt = nrm.dtype
    k = len(nrm)
    n_dot_l, lvec, ldir = inc.n_dot_l, inc.to_light, inc.direction
    lit = n_dot_l > 0.0
    if phong:  # r . v = 2 (n . l)(n . v) - l . v
        if v is None:
            lz = lvec[:, 2] if lvec is not None else dt.type(ldir[2])
            spec = 2.0 * n_dot_l * nrm[:, 2] - lz
        else:
            l_dot_v = rowdot(lvec, v) if lvec is not None else dot(v, ldir)
            spec = 2.0 * n_dot_l * n_dot_v - l_dot_v
    elif v is None and lvec is None:  # one direction, infinite viewer: one half vector
        h = ldir + (0.0, 0.0, 1.0)
        hn = math.sqrt(h.dot(h))  # np.linalg.norm's value (its sqrt of h . h), without its checks
        spec = dot(nrm, h / hn) if hn > 0 else np.zeros(k, dt)
    else:  # a half vector per point
        if lvec is None:
            h = v + ldir.astype(dt)
        else:
            h = lvec
            if v is None:
                h[:, 2] += 1.0
            else:
                h += v
        with np.errstate(divide="ignore", invalid="ignore"):
            hinv = 1.0 / np.sqrt(rowdot(h, h))
        hinv[~np.isfinite(hinv)] = 0.0
        spec = rowdot(nrm, h)
        spec *= hinv
    np.maximum(spec, 0.0, out=spec)
    return spec, lit


def _shine(base: np.ndarray, lit: np.ndarray, shininess) -> np.ndarray:
    """f_i (base)+^shininess (n,) of a run's points from their ``_specular_base`` (base,
    lit) (n,) (base overwritten); shininess a float for every point, or (n,) one each."""
    if isinstance(shininess, float) and shininess == 0.0:
        return lit.astype(base.dtype)
    power_inplace(base, shininess.stretches() if isinstance(shininess, _ByRun) else shininess)
    base *= lit
    return base
