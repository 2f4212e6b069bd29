"""Example scenes (``scenes/``) and studies (``studies/``), installed as ``meshlight.data``."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent


def example_path(relative: str) -> Path:
    """The path of a shipped example file, e.g. ``example_path("scenes/default.toml")``."""
    return ROOT / relative
