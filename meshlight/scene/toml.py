"""The file form of a table: reading a TOML file, tables as plain data, and writing TOML.

``read_toml`` turns every way reading can fail into a one-line ``MeshlightError`` naming the
file (``files.read_text``'s, and invalid TOML). ``plain`` turns tables (dataclasses) into
dicts of lists, floats and strings, and ``to_toml`` writes such a dict: a minimal emitter,
since ``tomllib`` only reads, for scalars, lists of scalars, tables and arrays of tables.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tomllib
from pathlib import Path
from typing import Any

from ..errors import MeshlightError
from ..files import read_text


def read_toml(path: str | os.PathLike, what: str = "scene file") -> dict[str, Any]:
    """The TOML file at ``path`` as a dict; ``what`` names it in messages (read through
    ``files.read_text``: its errors for a missing, unreadable or non-UTF-8 file)."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise MeshlightError(f"{Path(path)}: not valid TOML: {e}") from None


def plain(obj: Any, defaults: bool = True) -> Any:
    """Dataclasses -> dicts (None fields dropped), tuples -> lists, Paths -> str.

    defaults=False: only the fields whose value differs from their field's default (a field
    of None where the default is not None kept as None), and none that is not compared
    (``compare=False``)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if defaults:
                if v is not None:
                    out[f.name] = plain(v)
            elif f.compare and not _is_default(f, v):
                out[f.name] = None if v is None else plain(v, defaults)
        return out
    if isinstance(obj, tuple | list):
        return [plain(v, defaults) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _is_default(f: dataclasses.Field, value: Any) -> bool:
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        return False
    return isinstance(value, bool) == isinstance(default, bool) and value == default


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise MeshlightError(f"cannot write {v!r} to TOML")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")  # TOML: DEL too
    if isinstance(v, list) and not any(isinstance(x, dict) for x in v):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise MeshlightError(f"cannot write {v!r} to TOML")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def to_toml(d: dict[str, Any], prefix: str = "") -> str:
    """``d`` (plain data) as TOML text: its scalars first, then its tables and arrays of
    tables (``[prefix.key]``, ``[[prefix.key]]``)."""
    lines = []
    for k, v in d.items():
        if not isinstance(v, dict) and not _is_table_array(v):
            lines.append(f"{k} = {_value(v)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            text += f"\n[{name}]\n" + to_toml(v, f"{name}.")
        elif _is_table_array(v):
            for item in v:
                text += f"\n[[{name}]]\n" + to_toml(item, f"{name}.")
    return text
