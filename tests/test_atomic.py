"""cosim.atomic: a write cut short (an exception in the writer, a full disk, a file-size
limit, Ctrl-C) leaves the previous file byte for byte and no temporary beside it; a folder
is replaced whole; and no other module of cosim renames files itself."""
from __future__ import annotations

import ast
import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cosim import atomic

ROOT = Path(__file__).resolve().parents[1]
OLD = b"previous contents\n" * 10


def _leftovers(folder: Path, keep=("f.bin",)):
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


class _FullDisk:
    """A file object that takes `room` bytes, then fails as a full disk does."""

    def __init__(self, real, room):
        self.real, self.room = real, room

    def write(self, data):
        take = data[:self.room]
        self.real.write(take)
        self.room -= len(take)
        if len(take) < len(data):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return len(data)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.real.close()


@pytest.mark.parametrize("how", ["bytes", "text", "json"])
def test_a_full_disk_mid_write_leaves_the_previous_file_and_no_temporary(tmp_path, monkeypatch,
                                                                         how):
    f = tmp_path / "f.bin"
    f.write_bytes(OLD)
    real_fdopen = os.fdopen
    monkeypatch.setattr(atomic.os, "fdopen",
                        lambda fd, mode, **kw: _FullDisk(real_fdopen(fd, mode, **kw), 7))
    write = {"bytes": lambda: atomic.write_bytes(f, b"x" * 100),
             "text": lambda: atomic.write_text(f, "y" * 100),
             "json": lambda: atomic.write_json(f, {"z": "z" * 100})}[how]
    with pytest.raises(OSError) as e:
        write()
    # the error names the file the caller asked for (for its one-line message), not the temp
    assert e.value.errno == errno.ENOSPC and e.value.filename == str(f)
    assert f.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_a_file_size_limit_leaves_the_previous_file_and_no_temporary(tmp_path):
    """A real failed write (RLIMIT_FSIZE: the kernel refuses the bytes past the limit)."""
    f = tmp_path / "f.bin"
    f.write_bytes(OLD)
    code = textwrap.dedent(f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
        from cosim import atomic
        try:
            atomic.write_bytes({str(f)!r}, b"n" * 100_000)
        except OSError as e:
            print(e.errno, e.filename)
            sys.exit(3)
    """)
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    assert r.stdout.split() == [str(errno.EFBIG), str(f)]
    assert f.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("exc", [RuntimeError("the writer failed"), KeyboardInterrupt()])
def test_a_writer_that_raises_leaves_the_previous_file(tmp_path, exc):
    f = tmp_path / "f.bin"
    f.write_bytes(OLD)
    with pytest.raises(type(exc)):
        with atomic.replacing(f) as tmp:
            assert tmp.parent == f.parent and tmp.name.startswith(".") and tmp.exists()
            tmp.write_bytes(b"half a pic")
            raise exc
    assert f.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_a_document_that_is_not_json_writes_nothing(tmp_path):
    f = tmp_path / "f.bin"
    f.write_bytes(OLD)
    with pytest.raises(TypeError):
        atomic.write_json(f, {"x": object()})
    assert f.read_bytes() == OLD
    assert _leftovers(tmp_path) == []


def test_a_completed_write_replaces_the_file_with_ordinary_or_given_permissions(tmp_path):
    umask = os.umask(0o027)
    try:
        plain = tmp_path / "plain"
        plain.write_bytes(b"")            # what open() gives under this umask
        a = atomic.write_text(tmp_path / "sub" / "a.txt", "new")   # missing folder created
        with atomic.replacing(tmp_path / "b.bin") as tmp:
            tmp.write_bytes(b"b")
        c = atomic.write_bytes(tmp_path / "c.bin", b"c", 0o644)
    finally:
        os.umask(umask)
    assert a.read_text() == "new" and (tmp_path / "b.bin").read_bytes() == b"b"
    assert a.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "b.bin").stat().st_mode & 0o777 == 0o640
    assert c.stat().st_mode & 0o777 == 0o644
    assert _leftovers(tmp_path, keep=("plain", "sub", "b.bin", "c.bin")) == []
    assert _leftovers(tmp_path / "sub", keep=("a.txt",)) == []


def _folder(path: Path, files: dict) -> Path:
    path.mkdir()
    for k, v in files.items():
        (path / k).write_text(v)
    return path


@pytest.mark.parametrize("exchange", [True, False])
def test_a_folder_is_replaced_whole(tmp_path, monkeypatch, exchange):
    if not exchange:        # where renameat2 is missing: two renames
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    target = _folder(tmp_path / "res", {"a": "old a", "gone": "old only"})
    new = _folder(tmp_path / ".res.tmp", {"a": "new a", "b": "new b"})
    atomic.replace_folder(new, target)
    assert {p.name: p.read_text() for p in target.iterdir()} == {"a": "new a", "b": "new b"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]
    # into a place where nothing was
    atomic.replace_folder(_folder(tmp_path / ".x.tmp", {"c": "c"}), tmp_path / "x")
    assert (tmp_path / "x" / "c").read_text() == "c"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res", "x"]


def test_a_folder_swap_that_fails_leaves_the_previous_folder(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    target = _folder(tmp_path / "res", {"a": "old a"})
    with pytest.raises(FileNotFoundError):
        atomic.replace_folder(tmp_path / "never_written", target)
    assert {p.name: p.read_text() for p in target.iterdir()} == {"a": "old a"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_the_first_complete_folder_placed_is_kept(tmp_path):
    first = atomic.place_folder(_folder(tmp_path / ".u1", {"f": "one"}), tmp_path / "u")
    second = atomic.place_folder(_folder(tmp_path / ".u2", {"f": "two"}), tmp_path / "u")
    assert (first, second) == (True, False)
    assert (tmp_path / "u" / "f").read_text() == "one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["u"]


def _renames(path: Path):
    """Calls that rename a file: os.replace/os.rename, and Path.replace/rename (one argument;
    str.replace takes two)."""
    for n in ast.walk(ast.parse(path.read_text())):
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Attribute) \
                and n.func.attr in ("replace", "rename"):
            owner = n.func.value
            if isinstance(owner, ast.Name) and owner.id == "os":
                yield n.lineno
            elif len(n.args) == 1 and not (isinstance(owner, ast.Name)
                                           and owner.id == "dataclasses"):
                yield n.lineno


def test_no_module_but_cosim_atomic_renames_files():
    found = [f"{p.relative_to(ROOT)}:{line}" for p in sorted((ROOT / "cosim").rglob("*.py"))
             if p.name != "atomic.py" or p.parent.name != "cosim" for line in _renames(p)]
    assert found == []
    assert list(_renames(ROOT / "cosim" / "atomic.py"))      # the check sees a rename
