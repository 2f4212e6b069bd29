"""Files in and out, with one error type for everything the operating system refuses.

Writing is atomic: every file meshlight makes goes to a temporary file in the target's folder
and is renamed over the target only when complete (``os.replace``), so a failed write never
leaves a half-written file, and the file gets the permissions ``open`` would give (a file
it replaces keeps its own; a new one gets 0666 less the umask; ``mkstemp`` alone gives
0600).

Every ``OSError`` on the way (no such folder, permission denied, read-only file system, the
path is a folder, disk full, name too long) becomes a :class:`~meshlight.errors.FileAccessError`
naming the path and the reason. :func:`check_writable` (and :func:`check_writable_folder`)
find those failures *before* expensive work: they make and remove a probe file where the
output will go, so a render or a study is never computed only to find it cannot be saved.
Reading goes through :func:`read_bytes` / :func:`read_text` (text must be UTF-8; anything
else is refused with the byte offset, never a ``UnicodeDecodeError``).
"""

from __future__ import annotations

import contextlib
import errno as errno_codes
import os
import signal
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from .errors import FileAccessError, MeshlightError

# The process umask, read once at import (setting it is the only way to read it, and doing
# that later could race with threads creating files).
_UMASK = os.umask(0)
os.umask(_UMASK)

_ADVICE = {
    errno_codes.EACCES: "you may not write there; choose another folder",
    errno_codes.EPERM: "you may not write there; choose another folder",
    errno_codes.EROFS: "the file system is read-only; choose another folder",
    errno_codes.ENOSPC: "the disk is full; free some space or choose another disk",
    errno_codes.EDQUOT: "your disk quota is used up; free some space",
    errno_codes.ENAMETOOLONG: "use a shorter name",
    errno_codes.ENOTDIR: "a part of the path is a file, not a folder",
    errno_codes.EISDIR: "it is a folder; give a file name",
    errno_codes.ENOENT: "check the path",
}


def os_error(path, exc: OSError, doing: str, target: Path | None = None) -> FileAccessError:
    """The FileAccessError for ``exc`` raised while ``doing`` (e.g. "cannot write") ``path``
    (a symbolic link to ``target``, if given)."""
    reason = exc.strerror or str(exc)
    advice = _ADVICE.get(exc.errno, "")
    message = f"{_shown(path, target)}: {doing} it ({reason}){'; ' + advice if advice else ''}"
    return FileAccessError(message, path=path, reason=reason, errno=exc.errno)


def _shown(path, target: Path | None) -> str:
    """``path`` for a message, with the file it links to when that is another: the user
    knows the path they gave, the folder or file in trouble may be the target's."""
    if target is None or Path(target) == Path(path):
        return str(path)
    return f"{path} (a link to {target})"


def check_parent(path: Path, target: Path | None = None) -> None:
    """Refuse a path whose folder (that of ``target``, the file a link ``path`` points to,
    if given) does not exist (FileAccessError), before any work is done."""
    parent = Path(path if target is None else target).parent
    if not parent.is_dir():
        _refuse_a_loop(parent)
        what = "is not a folder" if parent.exists() else "does not exist"
        raise FileAccessError(
            f"{_shown(path, target)}: the folder {parent} {what}; create it first",
            path=path,
            reason=f"no folder {parent}",
            errno=errno_codes.ENOENT,
        )


def check_writable(path) -> Path:
    """Make sure ``path`` can be written, before the work that produces it (FileAccessError
    if not): its folder exists, it is not itself a folder, and a probe file can be created
    (and is removed) beside it, which finds read-only folders and file systems, missing
    permissions and system folders that refuse writes. Returns the path."""
    path = Path(path)
    target = _through_links(path)
    check_parent(path, target)
    if target.is_dir():
        _refuse_folder(path, target)
    _probe(target.parent, path, target)
    return path


def _through_links(path: Path) -> Path:
    """The file a symbolic link ``path`` points to (through every link), else ``path``:
    where ``open`` writes. Renaming onto the link itself replaced it with a file, and the
    file it pointed to kept its old contents. A loop of links (which ``realpath`` returns
    unresolved, and ``open`` refuses) is a FileAccessError."""
    if not path.is_symlink():
        return path
    try:
        os.stat(path)
    except OSError as exc:  # (a dangling link is fine: the write makes its file)
        if exc.errno == errno_codes.ELOOP:
            raise _loop(path) from None
    return Path(os.path.realpath(path))


def _refuse_a_loop(folder: Path) -> None:
    """Refuse ``folder`` (FileAccessError) if it, or a folder on its way, is a loop of
    symbolic links, naming the first such one: ``is_dir`` says only that it is missing."""
    try:
        os.stat(folder)
    except OSError as exc:
        if exc.errno != errno_codes.ELOOP:
            return
    else:
        return
    for part in (*reversed(folder.parents), folder):
        try:
            os.stat(part)
        except OSError as exc:
            if exc.errno == errno_codes.ELOOP:
                raise _loop(part) from None


def _loop(link: Path) -> FileAccessError:
    return FileAccessError(
        f"{link}: is a loop of symbolic links; remove or fix it",
        path=link,
        reason="a loop of symbolic links",
        errno=errno_codes.ELOOP,
    )


def _refuse_folder(path: Path, target: Path | None = None) -> None:
    raise FileAccessError(
        f"{_shown(path, target)}: is a folder; give a file name for the output",
        path=path,
        reason="is a folder",
        errno=errno_codes.EISDIR,
    )


def check_writable_folder(folder) -> Path:
    """Make sure files can be written in ``folder`` (created with its parents if missing),
    before the work that fills it (FileAccessError if not, e.g. a file of that name exists).
    Returns the folder."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise FileAccessError(
            f"{folder}: is a file, not a folder; give a folder for the output",
            path=folder,
            reason="is a file",
            errno=errno_codes.ENOTDIR,
        )
    make_folder(folder)
    _probe(folder, folder)
    return folder


def make_folder(folder) -> Path:
    """``mkdir -p folder``, with OS failures as FileAccessError. Returns the folder."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise FileAccessError(
            f"{folder}: a file of that name is in the way; give a folder for the output",
            path=folder,
            reason="is a file",
            errno=errno_codes.EEXIST,
        ) from None
    except OSError as exc:
        raise os_error(folder, exc, "cannot create the folder for") from None
    return folder


def _probe(folder: Path, path: Path, target: Path | None = None) -> None:
    """Make and remove a file in ``folder``, where ``path`` (a link to ``target``, if given)
    will be written; FileAccessError naming ``path`` if that fails."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".meshlight-probe-")
    except FileNotFoundError:  # the folder is there (checked) but takes no new files: /proc
        raise FileAccessError(
            f"{_shown(path, target)}: cannot write it (the folder {folder} does not take new "
            "files); choose another folder",
            path=path,
            reason="the folder does not take new files",
            errno=errno_codes.ENOENT,
        ) from None
    except OSError as exc:
        raise os_error(path, exc, "cannot write", target) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


@contextlib.contextmanager
def atomic_path(path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    If the block raises, the temporary file is removed and ``path`` is left as it was; an
    OSError (from the block or the rename) becomes a FileAccessError naming ``path``.
    The temporary name keeps the extension, for writers that look at it. A symbolic link
    is written through (the file it points to is replaced), as ``open`` writes.
    """
    path = Path(path)
    target = _through_links(path)
    check_parent(path, target)
    if target.is_dir():
        _refuse_folder(path, target)
    tmp = None  # the temporary file while it exists
    try:
        with _ctrl_c_held():  # (made and named at once: a Ctrl-C never falls in between)
            fd, name = tempfile.mkstemp(
                dir=target.parent, prefix=f".{target.name}.", suffix=target.suffix
            )
            os.close(fd)
            tmp = Path(name)
        yield tmp
        mode = _mode_of(target)
        with _ctrl_c_held():  # (moved and forgotten at once)
            os.chmod(tmp, mode)  # mkstemp makes 0600
            os.replace(tmp, target)
            tmp = None
    except OSError as exc:
        raise os_error(path, exc, "cannot write", target) from None
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                tmp.unlink()


def _mode_of(path: Path) -> int:
    """The permissions a file written at ``path`` gets, as ``open`` gives them: those of the
    file it replaces (a private 0600 file stays private, a script stays executable), else
    0666 less the umask."""
    try:
        st = os.stat(path)
    except OSError:
        return 0o666 & ~_UMASK
    return stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else 0o666 & ~_UMASK


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """SIGINT and SIGTERM held back (POSIX) for a few statements, then raised as usual: a
    Ctrl-C (or a SIGTERM, which the command line turns into one) that lands between making a
    temporary file and recording it (or between renaming it and forgetting it) would
    otherwise leave the file behind."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def atomic_write(path, writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp_path)`` to write the file, then move it onto ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8 unless told)."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding=encoding))


def check_file(path, what: str = "file") -> Path:
    """``path`` as a Path, or a FileAccessError if it is missing or a folder; ``what`` names
    the kind of file in the message ("scene file", "mesh file"). For readers that hand the
    path itself on (trimesh): ``read_bytes`` reads it too."""
    path = Path(path)
    if not path.exists():
        raise FileAccessError(
            f"{path}: no such {what}", path=path, reason="not found", errno=errno_codes.ENOENT
        )
    if path.is_dir():
        raise FileAccessError(
            f"{path}: is a folder, not a {what}",
            path=path,
            reason="is a folder",
            errno=errno_codes.EISDIR,
        )
    return path


def read_bytes(path, what: str = "file") -> bytes:
    """The bytes of ``path`` (FileAccessError if it is missing, a folder or unreadable:
    ``check_file``)."""
    path = check_file(path, what)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise os_error(path, exc, f"cannot read the {what}") from None


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of ``path`` (a leading byte-order mark is dropped); FileAccessError as
    :func:`read_bytes`, MeshlightError naming the first bad byte if it is not UTF-8."""
    data = read_bytes(path, what)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MeshlightError(
            f"{path}: the {what} is not UTF-8 text (byte {exc.start} is 0x{data[exc.start]:02x}); "
            "save it as UTF-8"
        ) from None
