"""What studies given as a plain list of row parameters (``tasks``) share: the simplification
and shadow studies. Their spec records mix in ``TaskList`` for the time limit's check and
their stored form (study.json's ``spec``), and their rows are ``TaskRow`` records."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

from ..errors import MeshlightError


@dataclass(frozen=True)
class TaskRow:
    """One row: its ``id``, ``index``, parameters, time limit (seconds) and ``row_fn``, the
    "module:function" that measures it in a worker."""

    id: str
    index: int
    params: dict[str, Any]
    timeout_s: float
    row_fn: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "row_fn": self.row_fn,
            "id": self.id,
            "index": self.index,
            "params": self.params,
            "timeout_s": self.timeout_s,
        }


class TaskList:
    """A mix-in for a frozen dataclass with fields ``tasks`` (tuple of dicts), ``timeout_s``
    (seconds per row), ``name`` and ``source`` (names the study in messages); the class
    says its rows' ``row_fn`` and ``row_id(i, task)``."""

    tasks: tuple[dict[str, Any], ...]
    timeout_s: float
    name: str
    source: str
    row_fn: ClassVar[str]

    def row_id(self, i: int, task: dict[str, Any]) -> str:
        raise NotImplementedError

    def rows(self) -> list[TaskRow]:
        """The rows, one per task in order."""
        return [
            TaskRow(self.row_id(i, t), i, dict(t), self.timeout_s, self.row_fn)
            for i, t in enumerate(self.tasks)
        ]

    def check_timeout(self) -> None:
        """A one-line error unless ``timeout_s`` is a finite number of seconds > 0."""
        if not (isinstance(self.timeout_s, (int, float)) and math.isfinite(self.timeout_s)):
            raise MeshlightError(f"{self.source}: timeout must be a number of seconds")
        if self.timeout_s <= 0:
            raise MeshlightError(f"{self.source}: timeout must be > 0 seconds")

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": 1,
            "name": self.name,
            "timeout": self.timeout_s,
            "tasks": [dict(t) for t in self.tasks],
        }

    @classmethod
    def from_stored(cls, data: dict[str, Any], source: str):
        """The spec as ``to_dict`` stored it (a study folder's study.json)."""
        try:
            return cls(tuple(data["tasks"]), float(data["timeout"]), data["name"], source)
        except (KeyError, TypeError, ValueError) as exc:
            raise MeshlightError(f"{source}: not a meshlight study record ({exc})") from None
