"""Material terms per point, for one vectorised call of the lighting kernel.

A scene's ``Material`` is one glMaterial state. The kernel (``lighting.light``) also lights k
points that each have their own material (several objects, front and back materials, vertex
colours through GL_COLOR_MATERIAL): a ``SurfaceMaterial`` holds the terms as arrays that
broadcast against the points, (3,) or (k, 3) RGB for ambient, diffuse, specular and
emission and () or (k,) for the shininess. ``SurfaceMaterial.gather`` picks the rows of a
palette of materials by an index per point, and comes back with the (3,) / () form when the
points all share one material, so that case costs what a single material costs.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import MeshlightError
from ..mesh import unsigned_max
from ..scene import Material

TERMS = ("ambient", "diffuse", "specular", "emission")
"""The colour terms of a material, as ``Material`` and ``SurfaceMaterial`` name them."""


@dataclass(frozen=True, eq=False)
class SurfaceMaterial:
    """Material terms that broadcast per point: ``ambient``, ``diffuse``, ``specular``,
    ``emission`` (3,) or (k, 3) float64 RGB, ``shininess`` () or (k,) float64 in [0, 128].

    ``uniform`` is True when every term is the (3,) / () form (one material for all)."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray

    @classmethod
    def of(cls, material: Material) -> SurfaceMaterial:
        """One scene material for every point (alpha dropped); read-only arrays, made once
        per material (``_uniform``)."""
        return _uniform(material)

    @classmethod
    def gather(cls, palette: Sequence[Material], index: np.ndarray | None) -> SurfaceMaterial:
        """The material of each point: ``palette[index[j]]`` for ``index`` (k,) int, or
        ``palette[0]`` for all when ``index`` is None. Equal materials are merged first, so
        points that all use one material get the uniform form."""
        palette = tuple(palette)
        if not palette:
            raise MeshlightError("SurfaceMaterial.gather: the material palette is empty")
        if index is None:
            return cls.of(palette[0])
        index = np.asarray(index)
        distinct: dict[Material, int] = {}
        merged = np.array([distinct.setdefault(m, len(distinct)) for m in palette], np.intp)
        rows = np.take(merged, index) if index.size else index.astype(np.intp)
        table = list(distinct)
        used = np.flatnonzero(np.bincount(rows, minlength=len(table)))
        if len(used) <= 1:
            return cls.of(table[int(used[0])] if used.size else palette[0])
        return cls.per_point(table, rows)

    @classmethod
    def per_point(cls, table: Sequence[Material], rows: np.ndarray) -> SurfaceMaterial:
        """The material ``table[rows[j]]`` of each point, for ``rows`` (k,) int, as (k, 3)
        and (k,) arrays even where the points share one (``gather`` merges first)."""
        # each term gathered channel by channel, (k, 3) column-major: gathers of short
        # rows are several times slower, and the kernel reads the terms a channel at a time
        terms, shininess = _term_tables(tuple(table))
        stacked = {t: np.take(terms[t], rows, 1).T for t in TERMS}
        return cls(**stacked, shininess=np.take(shininess, rows))

    @property
    def uniform(self) -> bool:
        # written out: asked once per run of a frame's palette lighting
        return (
            self.shininess.ndim == 0
            and self.ambient.ndim == 1
            and self.diffuse.ndim == 1
            and self.specular.ndim == 1
            and self.emission.ndim == 1
        )

    def frozen(self) -> SurfaceMaterial:
        """This material if its arrays are read-only, else one with read-only copies of
        them: what the lighting kernel's per-palette caches (keyed on the material) keep."""
        arrays = [getattr(self, t) for t in (*TERMS, "shininess")]
        if not any(a.flags.writeable for a in arrays):
            return self
        arrays = [np.array(a, dtype=np.float64) for a in arrays]
        for a in arrays:
            a.flags.writeable = False
        return SurfaceMaterial(*arrays[:4], shininess=arrays[4])

    def take(self, rows: np.ndarray) -> SurfaceMaterial:
        """The materials of the points ``rows`` (r,) (uniform terms stay as they are)."""
        return SurfaceMaterial(
            *(_rows(getattr(self, t), rows, 2) for t in TERMS),
            shininess=_rows(self.shininess, rows, 1),
        )

    def with_term(self, term: str, values: np.ndarray) -> SurfaceMaterial:
        """A copy with one colour term (a ``TERMS`` name) replaced by ``values`` (3,) or
        (k, 3) (GL_COLOR_MATERIAL: the vertex colour in place of that term)."""
        if term not in TERMS:
            raise MeshlightError(f"SurfaceMaterial: no colour term {term!r}; one of {TERMS}")
        return replace(self, **{term: np.asarray(values, dtype=np.float64)})


@dataclass(frozen=True, eq=False)
class MaterialIndex:
    """k points each in one of D materials: the terms as tables, ``ambient``, ``diffuse``,
    ``specular``, ``emission`` (D, 3) and ``shininess`` (D,) float64 (row d: material d),
    and ``index`` (k,) intp each point's row. The lighting kernel forms each per-light
    product once per material and gathers it per point (a gather of D values where
    per-point terms take a product per point): the cheap form for a few thousand points in
    a few materials (many more: ``MaterialRuns``)."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    emission: np.ndarray
    shininess: np.ndarray
    index: np.ndarray

    @classmethod
    def of(cls, table: Sequence[Material], index: np.ndarray) -> MaterialIndex:
        """Points in the materials ``table`` (D,), ``index`` (k,) int their rows."""
        terms, shininess = _term_tables(tuple(table))
        index = np.asarray(index, dtype=np.intp)  # (a gather converts other types each time)
        return cls(*(terms[t].T for t in TERMS), shininess=shininess, index=index)


@dataclass(frozen=True, eq=False)
class MaterialRuns:
    """k points in runs of one material each, in order: ``counts`` (r,) int how many points
    each run has (they add up to k; a run may be empty), ``materials`` (D,) the materials,
    each a ``Material`` or a uniform ``SurfaceMaterial``, and ``rows`` (r,) int each run's
    row of them (None: run i is in ``materials[i]``, r = D). Runs may repeat a material in
    any order: the rasterizer's order of pixels comes so (``ShadingInputs.pixel_runs``);
    the lighting kernel lights each block of points at once, the terms that differ between
    its runs repeated run by run (no gather, no per-point material arrays)."""

    materials: tuple[Material | SurfaceMaterial, ...]
    counts: np.ndarray
    rows: np.ndarray | None = None

    def resolved(self, k: int) -> tuple[tuple[SurfaceMaterial, ...], np.ndarray, np.ndarray]:
        """(the materials as ``SurfaceMaterial`` (D,), ``rows`` (r,) intp, ``counts`` (r,)
        int64) of runs covering the k points; an error when the counts do not add up to k,
        a row is not one of the materials' or a material is not uniform."""
        counts = np.asarray(self.counts, dtype=np.int64)
        d = len(self.materials)
        rows = np.arange(d) if self.rows is None else np.asarray(self.rows, dtype=np.intp)
        if len(counts) != len(rows) or int(counts.sum()) != k or (len(counts) and counts.min() < 0):
            raise MeshlightError(
                f"MaterialRuns: {len(counts)} runs of {int(counts.sum())} points in "
                f"{len(rows)} rows of materials do not cover the {k} points"
            )
        if unsigned_max(rows) >= d:
            raise MeshlightError(f"MaterialRuns: run rows must lie in [0, {d - 1}]")
        surfaces = _SURFACES.get(self.materials)
        if surfaces is None:
            # a caller's material whose arrays may change between calls is copied
            # read-only, so the per-palette caches never keep values it has since
            # overwritten; only palettes of scene Materials (immutable) are kept by identity
            surfaces = _surfaces(
                tuple(m.frozen() if isinstance(m, SurfaceMaterial) else m for m in self.materials)
            )
            if type(self.materials) is tuple and all(
                isinstance(m, Material) for m in self.materials
            ):
                _SURFACES.put(self.materials, surfaces)
        return surfaces, rows, counts


class IdentityMemo:
    """Results kept for arguments found again by their identity: for immutable tuples
    that callers hand over as the same object every frame (a world's palettes), which a
    ``functools.lru_cache`` would hash element by element on every call (a scene
    ``Material`` about 1 us: 50 us a 16-object Phong frame). Holds the arguments, so their
    ids are not reused while kept; forgets all once it holds ``size`` of them.

    ``weak``: for arguments that take weak references (NumPy arrays: a world's face rows),
    held weakly instead, and a result forgotten as soon as one of its arguments goes, so
    that the memo keeps no world's arrays (nor what was made of them) alive."""

    def __init__(self, size: int = 16, weak: bool = False) -> None:
        self._size = size
        self._weak = weak
        self._kept: dict[tuple[int, ...], tuple[tuple, object]] = {}

    def get(self, *args):
        """The result kept for these very objects, or None."""
        hit = self._kept.get(tuple(map(id, args)))
        if hit is None:
            return None
        kept = (r() for r in hit[0]) if self._weak else hit[0]
        if any(a is not b for a, b in zip(kept, args, strict=True)):
            return None
        return hit[1]

    def put(self, *args_and_result) -> None:
        """Keep the result (last) of the arguments (the others)."""
        *args, result = args_and_result
        if len(self._kept) >= self._size:
            self._kept.clear()
        key = tuple(map(id, args))
        if self._weak:
            # (called as an argument is freed, before its id can be another object's)
            def forget(_, key=key, kept=self._kept):
                kept.pop(key, None)

            args = [weakref.ref(a, forget) for a in args]
        self._kept[key] = (tuple(args), result)


_SURFACES = IdentityMemo()  # a MaterialRuns' scene Materials -> their ``_surfaces``


# Made once per material (palette) and kept: a frame of many materials would otherwise build
# these small arrays again every frame (about 10 us a material). Read-only, as they are shared.
@functools.lru_cache(maxsize=1024)
def _uniform(material: Material) -> SurfaceMaterial:
    """``SurfaceMaterial.of`` ``material``: its terms (3,) and shininess (), read-only."""
    arrays = [np.array(getattr(material, t)[:3], dtype=np.float64) for t in TERMS]
    arrays.append(np.array(float(material.shininess)))
    for a in arrays:
        a.flags.writeable = False
    return SurfaceMaterial(*arrays[:4], shininess=arrays[4])


@functools.lru_cache(maxsize=64)
def _surfaces(materials: tuple[Material | SurfaceMaterial, ...]) -> tuple[SurfaceMaterial, ...]:
    """``materials`` as ``SurfaceMaterial`` (made once per palette); an error when one is
    not uniform."""
    surfaces = tuple(SurfaceMaterial.of(m) if isinstance(m, Material) else m for m in materials)
    if not all(m.uniform for m in surfaces):
        raise MeshlightError("MaterialRuns: a run's material must be uniform")
    return surfaces


@functools.lru_cache(maxsize=64)
def _term_tables(table: tuple[Material, ...]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The materials ``table`` (D,) as a (3, D) array per colour term (a row per channel)
    and their shininess (D,), read-only."""
    terms = {t: np.array([getattr(m, t)[:3] for m in table], np.float64).T.copy() for t in TERMS}
    shininess = np.array([m.shininess for m in table], dtype=np.float64)
    for a in (*terms.values(), shininess):
        a.flags.writeable = False
    return terms, shininess


def _rows(a: np.ndarray, rows: np.ndarray, per_point_ndim: int) -> np.ndarray:
    return np.take(a, rows, axis=0) if a.ndim == per_point_ndim else a
