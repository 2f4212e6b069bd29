"""One error type for everything the operating system refuses, found before the work."""

import errno
import os
from pathlib import Path

import pytest

from meshlight import files
from meshlight.errors import FileAccessError, MeshlightError

# a folder the system refuses new files in, even for root (a read-only folder is not one for
# root, who may write anywhere on a writable file system)
SYSTEM_FOLDER = "/sys"
needs_sys = pytest.mark.skipif(not os.path.isdir(SYSTEM_FOLDER), reason="no /sys here")
as_root = os.name == "posix" and os.geteuid() == 0


def _refused(fn, *args, match):
    with pytest.raises(FileAccessError, match=match) as err:
        fn(*args)
    assert "\n" not in str(err.value) and isinstance(err.value, MeshlightError)
    return err.value


def test_an_output_path_that_is_a_folder_is_refused(tmp_path):
    e = _refused(files.check_writable, tmp_path, match="is a folder; give a file name")
    assert e.errno == errno.EISDIR and e.path == tmp_path
    _refused(files.atomic_write_bytes, tmp_path, b"x", match="is a folder")
    assert list(tmp_path.iterdir()) == []


def test_a_missing_folder_or_a_file_in_the_way_is_refused(tmp_path):
    _refused(
        files.check_writable, tmp_path / "no" / "x.png", match="the folder .*no does not exist"
    )
    (tmp_path / "f").write_text("")
    _refused(files.check_writable, tmp_path / "f" / "x.png", match="is not a folder")
    _refused(files.check_writable_folder, tmp_path / "f", match="is a file, not a folder")
    _refused(files.make_folder, tmp_path / "f" / "sub", match="cannot create the folder")


@needs_sys
def test_a_system_folder_that_refuses_writes(tmp_path):
    e = _refused(files.check_writable, f"{SYSTEM_FOLDER}/x.png", match="cannot write it")
    assert e.errno in (errno.EACCES, errno.EPERM, errno.EROFS)
    _refused(files.atomic_write_bytes, f"{SYSTEM_FOLDER}/x.png", b"x", match="cannot write it")
    _refused(files.check_writable, "/proc/x.png", match="does not take new files")


@pytest.mark.skipif(as_root, reason="root may write in a read-only folder")
def test_a_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        e = _refused(files.check_writable, folder / "x.png", match="Permission denied")
        assert "choose another folder" in str(e)
        _refused(files.check_writable_folder, folder / "sub", match="cannot create the folder")
    finally:
        folder.chmod(0o755)


def test_an_os_error_while_writing_leaves_nothing_and_names_the_path(tmp_path):
    def disk_full(tmp):
        tmp.write_bytes(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")

    target = tmp_path / "x.png"
    e = _refused(files.atomic_write, target, disk_full, match="No space left on device")
    assert "the disk is full" in str(e) and e.path == target
    assert list(tmp_path.iterdir()) == []  # no temporary file, no half-written target


def test_the_probe_leaves_nothing_behind(tmp_path):
    assert files.check_writable(tmp_path / "x.png") == tmp_path / "x.png"
    assert files.check_writable_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert [p.name for p in tmp_path.rglob("*")] == ["a", "b"]


def test_reading_refuses_missing_folders_and_text_that_is_not_utf8(tmp_path):
    _refused(files.read_bytes, tmp_path / "none.toml", "scene file", match="no such scene file")
    _refused(files.read_text, tmp_path, "scene file", match="is a folder, not a scene file")
    bad = tmp_path / "latin1.toml"
    bad.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(
        MeshlightError, match=r"not UTF-8 text \(byte 11 is 0xe9\); save it as UTF-8"
    ):
        files.read_text(bad, "scene file")
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbfa = 1\n")
    assert files.read_text(bom) == "a = 1\n"


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_a_file_written_over_keeps_its_permissions_as_open_would(tmp_path):
    """A private (0600) file rewritten atomically became 0644 (0666 less the umask: what a
    new file gets), readable by everyone, and a script lost its execute bits; ``open``
    keeps the file's own permissions."""
    for mode in (0o600, 0o755, 0o640):
        target = tmp_path / "out.txt"
        target.write_text("old")
        target.chmod(mode)
        files.atomic_write_text(target, "new")
        assert target.read_text() == "new"
        assert target.stat().st_mode & 0o777 == mode
        target.unlink()
    fresh = files.atomic_write_bytes(tmp_path / "fresh.bin", b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert fresh.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links")
def test_a_symbolic_link_is_written_through_as_open_writes(tmp_path):
    """Writing to a link replaced the link with a new file: the file it pointed to kept its
    old contents (and the link was gone). Now that file is replaced, the link stays, as
    ``open(link, "w")`` would do; a dangling link gets its file made."""
    data = tmp_path / "data"
    data.mkdir()
    target = data / "out.png"
    target.write_bytes(b"old")
    link = tmp_path / "out.png"
    link.symlink_to(target)
    assert files.check_writable(link) == link
    files.atomic_write_bytes(link, b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"
    assert sorted(os.listdir(tmp_path)) == ["data", "out.png"] and os.listdir(data) == ["out.png"]
    dangling = tmp_path / "later.csv"
    dangling.symlink_to(data / "later.csv")
    files.atomic_write_text(dangling, "a,b\n")
    assert dangling.is_symlink() and (data / "later.csv").read_text() == "a,b\n"


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links")
def test_a_loop_of_symbolic_links_is_refused_not_replaced(tmp_path):
    """``realpath`` returns a looping link unresolved, so the write replaced the link with a
    regular file where ``open`` fails ("too many levels of symbolic links"). Now refused in
    one line naming the path, and the links are left as they were."""
    loop = tmp_path / "loop"
    loop.symlink_to("loop")
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    a.symlink_to("b.txt")
    b.symlink_to("a.txt")
    for path in (loop, a):
        for fn, *args in ((files.check_writable,), (files.atomic_write_text, "x")):
            e = _refused(fn, path, *args, match="is a loop of symbolic links; remove or fix it")
            assert str(e).startswith(f"{path}: ") and e.path == path and e.errno == errno.ELOOP
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt", "loop"]
    assert all(p.is_symlink() for p in (loop, a, b))
    assert os.readlink(loop) == "loop" and os.readlink(a) == "b.txt"


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links")
def test_a_loop_of_symbolic_links_on_the_way_to_a_file_is_named(tmp_path, monkeypatch):
    """A folder of the path that loops was reported as missing ("the folder loopdir does
    not exist; create it first"): now as the loop it is, by the name of the looping link."""
    monkeypatch.chdir(tmp_path)
    Path("loopdir").symlink_to("loopdir")
    Path("real").mkdir()
    Path("real/a").symlink_to("b")
    Path("real/b").symlink_to("a")
    cases = [(Path("loopdir/x.txt"), "loopdir"), (Path("real/a/deeper/x.txt"), "real/a")]
    for path, loop in cases:
        for fn, *args in ((files.check_writable,), (files.atomic_write_text, "x")):
            e = _refused(fn, path, *args, match="is a loop of symbolic links; remove or fix it")
            assert str(e).startswith(f"{loop}: ") and e.errno == errno.ELOOP
            assert e.path == Path(loop)
    assert sorted(os.listdir(".")) == ["loopdir", "real"] and os.readlink("loopdir") == "loopdir"
    assert sorted(os.listdir("real")) == ["a", "b"]


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links")
def test_a_link_that_cannot_be_written_through_is_named_as_given(tmp_path):
    """The error named the link's resolved target only (``.../nowhere/x.txt: the folder
    .../nowhere does not exist``), a path the user never typed: now the link, and what it
    points to."""
    link = tmp_path / "dang2"
    link.symlink_to("nowhere/x.txt")
    target = tmp_path / "nowhere" / "x.txt"
    shown = f"{link} (a link to {target}): the folder {target.parent} does not exist"
    for fn, *args in ((files.check_writable,), (files.atomic_write_text, "x")):
        e = _refused(fn, link, *args, match="create it first")
        assert str(e).startswith(shown) and e.path == link
    (tmp_path / "folder").mkdir()
    to_folder = tmp_path / "to-folder"
    to_folder.symlink_to("folder")
    for fn, *args in ((files.check_writable,), (files.atomic_write_text, "x")):
        e = _refused(fn, to_folder, *args, match="is a folder; give a file name")
        assert str(e).startswith(f"{to_folder} (a link to {tmp_path / 'folder'}): ")
