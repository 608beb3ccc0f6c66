"""The one way cosim puts a file or a folder in place: written beside it under a temporary
name, then renamed over it, so a reader sees the previous whole file or the new whole one,
never half.

When a write fails (an exception in the writer, a full disk, `ulimit -f`, a quota, Ctrl-C)
the temporary is removed and the target is left as it was; an OSError names the target, not
the temporary, so that the caller's one-line message says which file could not be written.
Temporaries are `.<name>.<random>.tmp` beside the target (same file system, so the rename is
atomic; the leading dot keeps them out of globs; unique per call, so threads never share one).
"""
from __future__ import annotations

import ctypes
import errno
import json
import os
import secrets
import shutil
from contextlib import contextmanager
from pathlib import Path

from .interrupt import deferred

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _named(e: OSError, path: Path) -> OSError:
    return OSError(e.errno, e.strerror, str(path))


def _create_temp(path: Path, mode: int | None):
    """(fd, temp path) of a new empty file beside `path`: permissions as an ordinary file
    (0666 less the umask, applied by the kernel) unless `mode` is given."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666)
                break
            except FileExistsError:
                continue
    except OSError as e:
        raise OSError(e.errno, e.strerror, str(e.filename or path.parent)) from None
    if mode is not None:
        try:
            os.fchmod(fd, mode)
        except BaseException:
            os.close(fd)
            tmp.unlink(missing_ok=True)
            raise
    return fd, tmp


@contextmanager
def replacing(path, mode: int | None = None):
    """Yield a temporary path beside `path` for a writer that wants a file name (a compiler,
    matplotlib, a zip writer); when the block ends normally it replaces `path`, otherwise it
    is removed. The writer may replace the temporary itself (gcc does); `mode`, when given,
    is set after the block."""
    path = Path(path)
    fd, tmp = _create_temp(path, None)
    os.close(fd)
    try:
        yield tmp
        if mode is not None:
            os.chmod(tmp, mode)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise _named(e, path) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _write(path, write, mode: int | None, text: bool = False) -> Path:
    path = Path(path)
    fd, tmp = _create_temp(path, mode)
    try:
        with (os.fdopen(fd, "w", encoding="utf-8") if text else os.fdopen(fd, "wb")) as f:
            write(f)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise _named(e, path) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_bytes(path, data: bytes, mode: int | None = None) -> Path:
    """`path` replaced whole by `data`; `mode` (else 0666 less the umask) set before the
    rename, so the file is never seen with other permissions."""
    return _write(path, lambda f: f.write(data), mode)


def write_text(path, text: str, mode: int | None = None) -> Path:
    """`path` replaced whole by `text` (UTF-8)."""
    return write_bytes(path, text.encode("utf-8"), mode)


def write_json(path, doc, mode: int | None = None, **dump) -> Path:
    """`path` replaced whole by `doc` as `json.dump(doc, **dump)` writes it (streamed: a
    document that fails half way, or cannot be serialised at all, leaves the previous file)."""
    return _write(path, lambda f: json.dump(doc, f, **dump), mode, text=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one renameat2(RENAME_EXCHANGE) call; False where the call (or the
    file system) does not offer it."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    if ctypes.get_errno() in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()), str(b))


def replace_folder(new, target, old=None) -> None:
    """Put the complete folder `new` at `target`, replacing what was there: one exchange on
    Linux, else two renames with SIGINT/SIGTERM held back, the previous folder parked at
    `old` (default `.<name>.old-<pid>` beside it, which a recovery can recognise) and then
    removed."""
    new, target = Path(new), Path(target)
    old = Path(old) if old is not None else target.with_name(f".{target.name}.old-{os.getpid()}")
    parked = False
    with deferred():
        if target.is_dir() and _exchange(new, target):
            shutil.rmtree(new, ignore_errors=True)      # `new` now holds the previous folder
            return
        shutil.rmtree(old, ignore_errors=True)
        if target.exists():
            os.rename(target, old)
            parked = True
        try:
            os.rename(new, target)
        except BaseException:
            if parked:                  # the previous folder back where it was
                os.rename(old, target)
            raise
    if parked:
        shutil.rmtree(old, ignore_errors=True)


def place_folder(new, target) -> bool:
    """Rename the complete folder `new` to `target` unless a complete one is there already
    (another process was first: same content by construction); then `new` is removed.
    True when `new` became `target`."""
    new, target = Path(new), Path(target)
    try:
        os.replace(new, target)
        return True
    except OSError:
        shutil.rmtree(new, ignore_errors=True)
        return False
