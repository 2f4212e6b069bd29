"""``Scene``: the whole description of one image, its readers and writers, and
``check_value`` (one value checked as a scene key, for callers such as studies)."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from ..errors import MeshlightError
from ..files import atomic_write_text
from .checker import Checker, CheckError, at, build_table, where
from .editing import apply_overrides, split_key
from .meshes import MeshSpec
from .objects import ObjectSpec
from .tables import (
    GL_DEFAULT_LIGHT,
    Camera,
    ColorMaterial,
    Fog,
    ImageSpec,
    Light,
    LightModel,
    Material,
    RenderSpec,
    ShadowMapSpec,
)
from .toml import plain, read_toml, to_toml

ONE_FORM = "give [mesh] (one object) or [[objects]], not both"


@dataclass(frozen=True)
class Scene:
    """A whole scene; ``Scene()`` is all defaults. ``source`` (not compared) names its file.

    ``material`` is glMaterial's GL_FRONT (GL_FRONT_AND_BACK when ``back_material`` is None);
    ``back_material`` is GL_BACK, used for back faces under two-sided lighting.

    A new table is one field here (its class in the annotation) and one check in
    ``__post_init__``: ``c.table(name)`` for a table, ``c.tables(name)`` for an array of
    tables.
    """

    _KEY: ClassVar[str] = ""
    version: int = 1
    mesh: MeshSpec = field(default_factory=MeshSpec)
    camera: Camera = field(default_factory=Camera)
    image: ImageSpec = field(default_factory=ImageSpec)
    render: RenderSpec = field(default_factory=RenderSpec)
    light_model: LightModel = field(default_factory=LightModel)
    lights: tuple[Light, ...] = (GL_DEFAULT_LIGHT,)
    material: Material = field(default_factory=Material)
    back_material: Material | None = None
    color_material: ColorMaterial | None = None
    fog: Fog | None = None
    shadow_map: ShadowMapSpec = field(default_factory=ShadowMapSpec)
    objects: tuple[ObjectSpec, ...] = ()
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        c = Checker(self)
        v = self.version
        if isinstance(v, bool) or not isinstance(v, int) or v != 1:
            raise c.fail("version", f"only version 1 is known, got {v!r}")
        for name in (
            "mesh",
            "camera",
            "image",
            "render",
            "light_model",
            "material",
            "shadow_map",
        ):
            c.table(name, optional=False)
        c.table("back_material")
        c.table("color_material")
        c.table("fog")
        c.tables("lights", defaults=Light.defaults)
        if c.tables("objects") and self.mesh != MeshSpec():
            raise c.fail("objects", ONE_FORM)
        if self.source is not None and not isinstance(self.source, str):
            c.set("source", str(self.source))

    @property
    def object_specs(self) -> tuple[ObjectSpec, ...]:
        """The scene's objects: its ``[[objects]]``, or the one object of ``[mesh]`` (placed
        as it is, with the scene's ``[material]``)."""
        return self.objects or (ObjectSpec(mesh=self.mesh),)

    @property
    def culls_back_faces(self) -> bool:
        """Whether back faces are left out: ``render.cull_backfaces`` and not
        ``light_model.two_side`` (two-sided lighting draws the inside too). The rasterizer's
        rule, which the exact references follow."""
        return self.render.cull_backfaces and not self.light_model.two_side

    # -- reading ---------------------------------------------------------------------------
    @classmethod
    def from_dict(
        cls,
        d: Mapping[str, Any],
        base_dir: str | os.PathLike | None = None,
        source: str | None = None,
    ) -> Scene:
        """A validated scene from a dict shaped like the TOML file.

        A relative ``mesh.path`` resolves against ``base_dir`` (default: the working
        directory). ``source`` names the origin in error messages (default ``<dict>``).
        """
        return cls._parse(d, base_dir, source, source or "<dict>")

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Scene:
        """Read a scene file; a relative ``mesh.path`` is relative to the file's folder."""
        p = Path(path)
        return cls._parse(read_toml(p), p.parent.absolute(), str(p), str(p))

    @classmethod
    def _parse(cls, d, base_dir, source, origin) -> Scene:
        if not isinstance(d, Mapping):
            raise MeshlightError(f"{origin}: a scene must be a table (dict), got {d!r}")
        if "source" in d:
            raise CheckError(origin, "source", "unknown key (set by the reader, not a file)")
        if "mesh" in d and d.get("objects"):
            raise CheckError(origin, "objects", ONE_FORM)
        base = Path(base_dir).expanduser().absolute() if base_dir is not None else None
        with at(origin=origin, base_dir=base):
            return build_table(cls, {**d, "source": source}, "")

    # -- writing ---------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """A plain dict (lists, floats, strings) that from_dict reads back to an equal scene.

        Every key is written; None-valued optional ones are left out (so is ``fog`` when
        there is none, and ``lights = []`` stands for no lights).
        """
        out = plain(self)
        out.pop("source", None)
        if self.objects:
            out.pop("mesh")
        else:
            out.pop("objects")
        return out

    def identity(self) -> dict[str, Any]:
        """The keys of the scene that differ from their defaults, as plain data (as
        ``to_dict``; a table all at its defaults left out): equal scenes have equal
        identities, and a key added to the format later, at its default, leaves every
        identity as it was (a study's row ids are hashes of it, so ``--resume`` still finds
        rows recorded before). A key's default here is its table's (a listed light after
        the first is dark: its diffuse and specular are written)."""
        return plain(self, defaults=False)

    def to_toml(self) -> str:
        """The scene as TOML text."""
        return to_toml(self.to_dict())

    def save(self, path: str | os.PathLike) -> Path:
        """Write to_toml() to path atomically (``meshlight.files``); returns the path."""
        return atomic_write_text(path, self.to_toml())

    # -- changing --------------------------------------------------------------------------
    def replace(self, **fields) -> Scene:
        """A copy with top-level fields replaced (tables as dataclasses or dicts), re-validated."""
        unknown = set(fields) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            valid = ", ".join(f.name for f in dataclasses.fields(self))
            raise MeshlightError(
                f"scene.replace: unknown field(s) {sorted(unknown)}; valid: {valid}"
            )
        with at(origin=self.source or "<python>"):
            return dataclasses.replace(self, **fields)

    def with_overrides(self, overrides: Mapping[str, Any], origin: str = "overrides") -> Scene:
        """A copy with dotted keys set, re-validated: ``{"render.shading": "phong"}``.

        Keys are TOML paths (``image.width``, ``mesh.sphere.level``, ``lights[0].diffuse``);
        a value of None removes the key (back to its default; ``{"fog": None}`` removes fog).
        Setting one side of an exclusive pair drops the other (mesh.path / mesh.sphere,
        level / frequency, simplify faces / ratio). A relative new mesh.path is relative to
        the working directory. Errors name the key and ``origin`` (e.g. "command line").
        """
        d = apply_overrides(self.to_dict(), overrides, Scene, origin)
        origin = f"{self.source} with {origin}" if self.source else origin
        return Scene._parse(d, None, self.source, origin)


def _canonical(parts: list[str | int]) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in parts).lstrip(".")


def check_value(
    key: str,
    value: Any,
    scene: Scene | Mapping[str, Any] | None = None,
    *,
    origin: str | None = None,
    label: str | None = None,
    base_dir: str | os.PathLike | None = None,
) -> Any:
    """``value`` checked as the scene key ``key`` and returned as the scene stores it.

    ``key`` is a dotted path as ``Scene.with_overrides`` takes (``"mesh.sphere.level"``,
    ``"lights[0].diffuse"``, a whole table such as ``"fog"``); the value is set in
    ``scene`` (a ``Scene`` or its dict form, default all defaults; a relative mesh path
    resolves against ``base_dir``) and the scene is validated, so every check the scene
    makes applies, including those across keys. ``origin`` defaults to the context's (the
    file being read, when called from a table's ``__post_init__`` under ``build_table``).
    A dict ``scene`` is validated first, and its own problems are reported as they are.
    Returns the normalised value (``check_value("material.diffuse", [1, 0, 0])`` ->
    ``(1.0, 0.0, 0.0, 1.0)``; a table comes back as its dataclass; None, which removes the
    key, gives the default).

    Raises ``CheckError`` as ``origin: label: problem``, ``label`` defaulting to ``key``
    (``check_value("mesh.sphere.level", 13, origin="study.toml", label="axes.level")``:
    ``study.toml: axes.level: must lie in [0, 12], got 13``). A problem the scene finds at
    another key (the value does not fit the rest of the scene) is told with that key:
    ``study.toml: axes.method: mesh.simplify.faces: give exactly one of faces or ratio``.
    """
    origin = where().origin if origin is None else origin
    label = key if label is None else label
    try:
        parts = split_key(key, origin)
    except CheckError as e:
        raise CheckError(origin, label, e.problem) from None
    here = _canonical(parts)
    if not isinstance(scene, Scene):  # its own problems are its own, not the value's
        scene = Scene._parse(scene or {}, base_dir, None, origin)
    try:
        d = apply_overrides(scene.to_dict(), {key: value}, Scene, origin)
        built = Scene._parse(d, base_dir, None, origin)
    except CheckError as e:
        if e.key in (here, str(key)):
            raise CheckError(origin, label, e.problem) from None
        if e.key.startswith((f"{here}.", f"{here}[")):
            raise CheckError(origin, label + e.key[len(here) :], e.problem) from None
        raise CheckError(origin, label, f"{e.key}: {e.problem}") from None
    node: Any = built
    for part in parts:
        if node is None:
            return None
        node = node[part] if isinstance(part, int) else getattr(node, part)
    return node
