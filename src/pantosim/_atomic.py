"""Atomic output: files and whole folders are written beside their target, then renamed over
it, so a reader only ever sees the old or the new, complete.

Staging names carry the writer's process id (``.<name>.<pid>.<random>.part``), so that the
leftovers of a writer that died are recognised and removed, and a live writer's are not. A
name proves nothing, though: a staging folder is swept only if it carries our marker
(``_ownership``), and staging files only inside folders that are ours.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import re
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from ._ownership import marker_of, write_marker

_STAGING = re.compile(r"^\..+\.(\d+)\.[^.]+\.part$")
_RENAME_EXCHANGE = 2  # renameat2 flag (Linux): swap two paths in one step


def write_atomic(path: str | Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp_path)``, then move the finished file to ``path`` in one rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=_prefix(path), suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~current_umask())  # mkstemp makes 0600; finished files get the usual mode
        os.replace(tmp, path)
    except BaseException as err:
        Path(tmp).unlink(missing_ok=True)
        if _is_disk_error(err):
            raise disk_error(err, path) from err
        raise


def write_text_atomic(path: str | Path, text: str) -> None:
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


@contextlib.contextmanager
def folder_atomically(target: str | Path, *, sweep: bool = True) -> Iterator[Path]:
    """Yield an empty staging folder beside ``target``; when the block ends without error the
    staging folder replaces ``target`` as a whole (the old folder, if any, is removed).
    ``sweep`` first removes dead writers' staging folders beside it (a study sweeps its cases'
    folder once at its start instead: listing it per case would cost O(cases²)). The writer
    replaces the staging folder's marker with that of its own kind."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    if sweep:
        clean_stale(target.parent)
    staging = Path(tempfile.mkdtemp(prefix=_prefix(target), suffix=".part", dir=target.parent))
    try:
        write_marker(staging, "staging")  # so that a sweep knows it for ours if this writer dies
        yield staging
        os.chmod(staging, 0o777 & ~current_umask())  # mkdtemp makes 0700
        _swap_in(staging, target)
    except BaseException as err:
        shutil.rmtree(staging, ignore_errors=True)
        if _is_disk_error(err):
            raise disk_error(err, target) from err
        raise


def _swap_in(staging: Path, target: Path) -> None:
    """Put ``staging`` at ``target``: a plain rename if there is no target yet, else an atomic
    exchange (Linux renameat2), else rename the old aside first (other systems)."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        shutil.rmtree(staging, ignore_errors=True)  # it now holds the old folder
        return
    old = Path(tempfile.mkdtemp(prefix=_prefix(target), suffix=".part", dir=target.parent))
    os.rmdir(old)
    os.rename(target, old)
    os.rename(staging, target)
    shutil.rmtree(old, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    return renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0


def clean_stale(folder: str | Path, *, files: bool = False) -> None:
    """Remove the staging folders in ``folder`` of writers that are no longer alive, those that
    carry our marker only; with ``files`` (for a folder that is ours) their staging files too."""
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return
    for entry in entries:
        match = _STAGING.match(entry.name)
        if not match or _alive(int(match.group(1))) or entry.is_symlink():
            continue
        if entry.is_dir():
            if marker_of(entry) is not None:
                shutil.rmtree(entry, ignore_errors=True)
        elif files and entry.is_file():
            entry.unlink(missing_ok=True)


def _prefix(path: Path) -> str:
    return f".{path.name}.{os.getpid()}."


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _is_disk_error(err: BaseException) -> bool:
    if isinstance(err, OSError) and err.errno in (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM):
        return True
    # the NetCDF/HDF5 library reports a full disk as "NetCDF: HDF error"
    return isinstance(err, RuntimeError | OSError) and "HDF error" in str(err)


def disk_error(err: BaseException, path: Path) -> OSError:
    """The error to report for a failed write: a full disk said as such."""
    reason = getattr(err, "strerror", None) or str(err)
    try:
        if shutil.disk_usage(path.parent if path.parent.exists() else ".").free < 16 * 2**20:
            return OSError(errno.ENOSPC, f"no space left on the device (while writing {path})")
    except OSError:
        pass
    code = getattr(err, "errno", None) or errno.EIO
    return OSError(code, f"cannot write {path}: {reason}")


def current_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
