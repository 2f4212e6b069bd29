"""Output paths checked before the work that fills them: a wrong extension is a usage error
(exit 2), a path the system will not let us write (missing or read-only folder, a folder in
the way, a system folder) a FileAccessError (exit 1), both before anything is computed."""

from __future__ import annotations

from pathlib import Path

from meshlight.errors import MeshlightError, UsageError


def mesh_output(path: Path) -> Path:
    """``path`` as a mesh output (.obj .ply .stl .off .glb) that can be written."""
    from meshlight.errors import MeshlightError
    from meshlight.files import check_writable
    from meshlight.io import mesh_format

    if path.is_dir():  # the system's answer before the extension's
        check_writable(path)
    try:
        mesh_format(path)
    except MeshlightError as exc:  # (a wrong flag value: a usage error)
        raise UsageError(str(exc)) from None
    return check_writable(path)


def image_output(path: Path) -> Path:
    """``path`` as an image output (.png .npy) that can be written."""
    from meshlight.files import check_writable
    from meshlight.renderer.image import image_format

    if path.is_dir():  # the system's answer before the extension's
        check_writable(path)
    try:
        image_format(path)
    except MeshlightError as exc:
        raise UsageError(str(exc)) from None
    return check_writable(path)
