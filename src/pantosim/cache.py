"""Caches of derived arrays (modes, residual flexibility): in memory, and on disk between runs.

An eigensolution of a long line takes seconds and depends only on the catenary's matrices, so
it is kept under a fingerprint of those matrices: in a small in-memory LRU cache, and as an
``.npz`` file in the cache folder, so that a second run of the same line (or a study worker)
skips the eigensolver. The folder is ``$PANTOSIM_CACHE`` if set (``off`` disables the disk
cache), else ``$XDG_CACHE_HOME/pantosim`` or ``~/.cache/pantosim``. Files are written
atomically, each with a tag naming our format and the file's own name, so that a file of the
user's in that folder is never read as ours nor pruned. What is read back is checked: the tag,
finite numbers, and the caller's ``check`` (modes: shapes and a residual of a few eigenpairs);
a file that fails is computed again and replaced. The folder is kept under DISK_LIMIT bytes by
deleting the least recently used of our files, so that a Monte Carlo study over stiffnesses
(new matrices in every case) cannot fill the disk.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import stat
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ._atomic import write_atomic
from ._notes import noted

MEMORY_SIZE = 8  # entries kept in memory (a sweep over speed or tolerances reuses them)
DISK_LIMIT = 2**30  # bytes of cache files kept on disk
FORMAT = "4"  # bump when the meaning of a cached value changes (4: files tagged as ours)
TAG = "pantosim_cache"  # the array in each file that names our format and the file
_OURS = re.compile(r"^[a-z ]+-[0-9a-f]{32}\.npz$")  # the names _path gives

_MEMORY: dict = {}


_DIGESTS: dict = {}  # recent fingerprints by the identity of their parts (kept alive here)


def fingerprint(*parts: sp.spmatrix | np.ndarray) -> str:
    """A digest of sparse matrices (shape, pattern, values) and arrays: equal digests, equal inputs.

    The digest of the same objects is remembered (models are never changed in place once
    built, see ``catenary.build_catenary``), so a rerun does not hash its matrices again."""
    key = tuple(id(part) for part in parts)
    known = _DIGESTS.get(key)
    if known is not None and all(a is b for a, b in zip(known[0], parts)):
        return known[1]
    digest = content_digest(*parts)
    while len(_DIGESTS) >= 4 * MEMORY_SIZE:
        _DIGESTS.pop(next(iter(_DIGESTS)))
    _DIGESTS[key] = (parts, digest)
    return digest


def content_digest(*parts: sp.spmatrix | np.ndarray) -> str:
    """A digest of sparse matrices and arrays by their content alone (``fingerprint`` without
    its memory, for arrays made on the spot)."""
    digest = hashlib.sha256()
    for part in parts:
        if sp.issparse(part):
            csr = sp.csr_matrix(part, copy=True)  # sorting must not touch the caller's matrix
            csr.sort_indices()
            arrays = (csr.indptr, csr.indices, csr.data)
        else:
            arrays = (np.asarray(part),)
        digest.update(repr(part.shape).encode())
        for array in arrays:
            digest.update(array.dtype.str.encode())
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def cache_dir() -> Path | None:
    """The disk cache's folder, or None when it is switched off."""
    setting = os.environ.get("PANTOSIM_CACHE")
    if setting is not None:
        return None if setting.strip().lower() in ("", "off", "0", "false") else Path(setting)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "pantosim"


def cached(key: tuple, compute: Callable[[], tuple[np.ndarray, ...]],
           check: Callable[[tuple[np.ndarray, ...]], bool] | None = None,
           what: str | None = None) -> tuple[np.ndarray, ...]:
    """``compute()`` (a tuple of arrays), memoised under ``key`` in memory and on disk. A value
    read from disk is used only if ``check(value)`` holds (when given); else it is computed
    again and the file replaced. A slow computation is announced as ``what`` (default: the
    key's first element). Treat the returned arrays as read-only."""
    value = _MEMORY.pop(key, None)
    if value is None:
        value = _from_disk(key)
        if value is not None and check is not None and not _holds(check, value):
            value = None
    if value is None:
        folder = cache_dir()
        later = f"; later runs read it from the cache ({folder})" if folder else " (the disk cache is off)"
        with noted(what or f"the {key[0]}", afterwards=later):
            value = tuple(compute())
        _to_disk(key, value)
    value = tuple(np.ascontiguousarray(v) for v in value)  # the kernel reads rows: C order, copied once
    while len(_MEMORY) >= MEMORY_SIZE:
        _MEMORY.pop(next(iter(_MEMORY)))
    _MEMORY[key] = value  # most recently used last
    return value


def _holds(check, value) -> bool:
    try:
        return bool(check(value))
    except (ValueError, IndexError, TypeError, ArithmeticError):  # a value of the wrong shape or kind
        return False


def _path(key: tuple) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    name = hashlib.sha256(repr((FORMAT, key)).encode()).hexdigest()[:32]
    return folder / f"{key[0]}-{name}.npz"


def _tag(path: Path) -> str:
    return f"pantosim-cache/{FORMAT} {path.name}"


def _from_disk(key: tuple):
    path = _path(key)
    if path is None:
        return None
    value = _read_ours(path)
    if value is None:
        return None
    if not all(v.dtype.kind in "fiub" and (v.dtype.kind != "f" or np.isfinite(v).all()) for v in value):
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # recently used: pruned last
    return value


def _read_ours(path: Path, *, tag_only: bool = False):
    """The arrays of one of our cache files (or, with ``tag_only``, True), None if it is not
    ours: missing, a link or not a regular file, unreadable, damaged, or without our tag."""
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return None
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as data:  # our handle: closed on error
            if TAG not in data.files or str(data[TAG]) != _tag(path):
                return None
            if tag_only:
                return True
            count = len(data.files) - 1
            return tuple(data[f"arr_{i}"] for i in range(count))
    except Exception:  # noqa: BLE001 - whatever numpy or zipfile make of a damaged file: not ours to use
        return None


def _to_disk(key: tuple, value: tuple) -> None:
    path = _path(key)
    if path is None:
        return

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:
            np.savez(handle, *value, **{TAG: np.array(_tag(path))})

    try:
        write_atomic(path, write)
        _prune(path.parent)
    except OSError:
        pass  # a read-only or full cache folder only costs the recomputation


def _prune(folder: Path) -> None:
    """Delete the least recently used of our cache files until they fit in DISK_LIMIT. Files
    that are not ours (by name and by tag) are neither counted nor deleted."""
    entries = []
    for path in folder.glob("*.npz"):
        if not _OURS.match(path.name):
            continue
        try:
            info = os.lstat(path)
        except OSError:
            continue  # removed meanwhile by another process
        if stat.S_ISREG(info.st_mode) and _read_ours(path, tag_only=True):
            entries.append((info.st_mtime, info.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= DISK_LIMIT:
            break
        path.unlink(missing_ok=True)
        total -= size
