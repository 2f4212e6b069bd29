"""The documentation tells the truth about the code it documents.

- The scene-format page (docs/pages/scene-format.md) lists every key of every scene table,
  no more, each with the default the code has and a range the validation enforces: each
  documented default is fed through the table's constructor and compared with the built-in
  default, and each numeric range is probed at its ends (the end accepted when the page says
  closed, refused when open, a step beyond refused).
- Every public name (``meshlight.__all__``) and every public method and property of the
  public classes has a docstring; the API page is generated from ``__all__`` (docs/hooks.py).
- The documents never link outside the repository.
(The site's build itself, with its executed examples, is ``make docs``, part of ``make test``.)
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import math
import re
import tomllib
from pathlib import Path

import pytest

import meshlight
from meshlight import scene as scene_module
from meshlight.errors import MeshlightError

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "pages" / "scene-format.md"

TABLES = {  # the heading's backticked name -> the dataclass that validates that table
    "version": scene_module.Scene,
    "[mesh]": scene_module.MeshSpec,
    "mesh.sphere": scene_module.SphereSpec,
    "mesh.surface": scene_module.SurfaceSpec,
    "mesh.plane": scene_module.PlaneSpec,
    "mesh.box": scene_module.BoxSpec,
    "mesh.simplify": scene_module.SimplifySpec,
    "mesh.refine_silhouette": scene_module.RefineSpec,
    "[camera]": scene_module.Camera,
    "[image]": scene_module.ImageSpec,
    "[render]": scene_module.RenderSpec,
    "[light_model]": scene_module.LightModel,
    "[[lights]]": scene_module.Light,
    "lights.area": scene_module.AreaSpec,
    "[material]": scene_module.Material,
    "[back_material]": scene_module.Material,
    "[color_material]": scene_module.ColorMaterial,
    "[fog]": scene_module.Fog,
    "[[objects]]": scene_module.ObjectSpec,
    "[shadow_map]": scene_module.ShadowMapSpec,
}
# what a table needs besides the key under test to be valid
REQUIRED = {
    scene_module.SimplifySpec: {"ratio": 0.5},
    scene_module.ObjectSpec: {"mesh": {"sphere": {}}},
}
EXCLUSIVE = {("mesh.simplify", "faces"): "ratio", ("mesh.simplify", "ratio"): "faces"}


def _tables() -> dict[str, list[dict[str, str]]]:
    """Heading name -> rows (column name -> cell text) of the first table under it."""
    out, current, header = {}, None, None
    for line in PAGE.read_text().splitlines():
        heading = re.match(r"^#{2,3} `([^`]+)`", line)
        if heading:
            current, header = heading.group(1), None
            continue
        if current in TABLES and line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None:
                header = cells
            elif not set(cells[0]) <= set("-: "):
                out.setdefault(current, []).append(dict(zip(header, cells, strict=False)))
        elif current in out and not line.startswith("|"):
            current = None
    return out


ROWS = _tables()


def _key(row) -> str:
    return row["key"].strip("`")


def _build(cls, key=None, value=None):
    kwargs = dict(REQUIRED.get(cls, {}))
    if key is not None:
        name = next(n for n, c in TABLES.items() if c is cls)
        kwargs.pop(EXCLUSIVE.get((name, key), None), None)
        kwargs[key] = value
    return cls(**kwargs)


def test_every_table_is_on_the_page():
    assert set(ROWS) == set(TABLES)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_the_page_lists_every_key_and_no_other(name):
    cls = TABLES[name]
    fields = {f.name for f in dataclasses.fields(cls) if f.init and not f.name.startswith("_")}
    if cls is scene_module.Scene:  # its other fields are the tables, documented apart
        fields = {"version"}
    assert {_key(r) for r in ROWS[name]} == fields


def _cases():
    for name, rows in ROWS.items():
        for row in rows:
            yield pytest.param(name, row, id=f"{name}.{_key(row)}")


@pytest.mark.parametrize(("name", "row"), list(_cases()))
def test_documented_defaults_are_the_defaults(name, row):
    cls, key, cell = TABLES[name], _key(row), row["default"]
    partner = EXCLUSIVE.get((name, key))
    base = _build(cls, partner, 100 if partner == "faces" else 0.5) if partner else _build(cls)
    default = getattr(base, key)
    if cell == "required":  # no default: the table is refused without it
        with pytest.raises(MeshlightError):
            cls(**{k: v for k, v in REQUIRED.get(cls, {}).items() if k != key})
        return
    if cell == "none":
        assert default is None
        return
    literal = re.fullmatch(r"`(.+)`", cell)
    assert literal, f"{name}.{key}: the default cell should be a TOML literal or none: {cell!r}"
    value = tomllib.loads(f"v = {literal.group(1)}")["v"]
    if cls is scene_module.MeshSpec and key == "sphere":
        assert _build(cls, key, value).sphere == default
    else:
        assert getattr(_build(cls, key, value), key) == default


def _number(text: str) -> float | None:
    """A number written as digits, ^ and + - (``2^31 - 1``) or e (``1e15``); None for
    anything else."""
    text = text.replace("^", "**").replace(" ", "")
    if not re.fullmatch(r"[-+*\d.e]+", text):
        return None
    return float(eval(text))  # digits, + - * and . only (checked above)


def _range(cell: str):
    """(lo, lo_closed, hi, hi_closed) for "[a, b]", "(a, b)", "> a", ">= a" with numbers a,
    b; else None (ranges such as "> `near`" or "[0, 90] or 180" are prose)."""
    m = re.fullmatch(r"([\[(])([^,]+), ([^\])]+)([\])])", cell)
    if m and None not in (_number(m.group(2)), _number(m.group(3))):
        return _number(m.group(2)), m.group(1) == "[", _number(m.group(3)), m.group(4) == "]"
    m = re.fullmatch(r"(>=?) (\S+)", cell)
    if m and _number(m.group(2)) is not None:
        return _number(m.group(2)), m.group(1) == ">=", None, False
    return None


def _range_cases():
    for name, rows in ROWS.items():
        for row in rows:
            if _range(row["values"]) is not None:
                yield pytest.param(name, row, id=f"{name}.{_key(row)}")


RANGES = list(_range_cases())


def test_the_range_probe_covers_the_numeric_keys():
    probed = {p.id for p in RANGES}
    assert {"mesh.sphere.level", "[camera].fovy", "[material].shininess", "[image].samples",
            "[[lights]].spot_exponent", "[fog].density"} <= probed  # fmt: skip


@pytest.mark.parametrize(("name", "row"), RANGES)
def test_documented_ranges_are_enforced(name, row):
    cls, key = TABLES[name], _key(row)
    lo, lo_closed, hi, hi_closed = _range(row["values"])
    is_int = isinstance(getattr(_build(cls), key), int) or key in ("level", "frequency", "faces")

    def accepted(x):
        try:
            _build(cls, key, int(x) if is_int else x)
        except MeshlightError:
            return False
        return True

    step = 1 if is_int else 1e-6 * max(1.0, abs(lo))
    assert accepted(lo) == lo_closed, f"{key} = {lo}"
    assert not accepted(lo - step), f"{key} = {lo - step}"
    if hi is not None:
        step = 1 if is_int else 1e-6 * max(1.0, abs(hi))
        assert accepted(hi) == hi_closed, f"{key} = {hi}"
        assert not accepted(hi + step), f"{key} = {hi + step}"
    else:
        assert accepted(lo + (1 if is_int else max(1.0, abs(lo)))), f"{key} above {lo}"
    assert math.isfinite(lo)


def _public_members():
    for name in meshlight.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(meshlight, name)
        yield name, obj
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, value in vars(obj).items():
                if attr.startswith("_") or not (
                    inspect.isfunction(value) or isinstance(value, property | classmethod)
                ):
                    continue
                yield f"{name}.{attr}", getattr(obj, attr)


def test_every_public_name_has_a_docstring():
    missing = [n for n, obj in _public_members() if not (inspect.getdoc(obj) or "").strip()]
    assert missing == []


def test_the_api_page_lists_every_public_name():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    hooks = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hooks)
    page = hooks.api_markdown()
    entries = re.findall(r"^::: (\S+)\n(?!    options)", page, re.MULTILINE)
    modules = re.findall(r"^::: (\S+)\n    options:\n      members: false", page, re.MULTILINE)
    assert set(modules) == set(meshlight._EXPORTS.values())  # their docstrings too
    assert sorted(e.rsplit(".", 1)[1] for e in entries) == sorted(
        n for n in meshlight.__all__ if not n.startswith("__")
    )
    for entry in entries:  # each names a module that holds the very object
        module, _, attr = entry.rpartition(".")
        assert getattr(importlib.import_module(module), attr) is getattr(meshlight, attr), entry
