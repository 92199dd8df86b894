"""Caches of derived arrays (modes, residual flexibility): in memory, and on disk between runs.

An eigensolution of a long line takes seconds and depends only on the catenary's matrices, so
it is kept under a fingerprint of those matrices: in a small in-memory LRU cache, and as an
``.npz`` file in the cache folder, so that a second run of the same line (or a study worker)
skips the eigensolver. The folder is ``$PANTOSIM_CACHE`` if set (``off`` disables the disk
cache), else ``$XDG_CACHE_HOME/pantosim`` or ``~/.cache/pantosim``. Files are written
atomically; an unreadable one is computed again and replaced. The folder is kept under
DISK_LIMIT bytes by deleting the least recently used files, so that a Monte Carlo study over
stiffnesses (new matrices in every case) cannot fill the disk.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ._atomic import write_atomic

MEMORY_SIZE = 8  # entries kept in memory (a sweep over speed or tolerances reuses them)
DISK_LIMIT = 2**30  # bytes of cache files kept on disk
FORMAT = "3"  # bump when the meaning of a cached value changes (3: residual columns (n_dofs, Q), C-ordered modes)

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
    digest = _digest(parts)
    while len(_DIGESTS) >= 4 * MEMORY_SIZE:
        _DIGESTS.pop(next(iter(_DIGESTS)))
    _DIGESTS[key] = (parts, digest)
    return digest


def _digest(parts) -> str:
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


def cached(key: tuple, compute: Callable[[], tuple[np.ndarray, ...]]) -> tuple[np.ndarray, ...]:
    """``compute()`` (a tuple of arrays), memoised under ``key`` in memory and on disk.
    Treat the returned arrays as read-only."""
    value = _MEMORY.pop(key, None)
    if value is None:
        value = _from_disk(key)
    if value is None:
        value = tuple(compute())
        _to_disk(key, value)
    value = tuple(np.ascontiguousarray(v) for v in value)  # the kernel reads rows: C order, copied once
    while len(_MEMORY) >= MEMORY_SIZE:
        _MEMORY.pop(next(iter(_MEMORY)))
    _MEMORY[key] = value  # most recently used last
    return value


def _path(key: tuple) -> Path | None:
    folder = cache_dir()
    if folder is None:
        return None
    name = hashlib.sha256(repr((FORMAT, key)).encode()).hexdigest()[:32]
    return folder / f"{key[0]}-{name}.npz"


def _from_disk(key: tuple):
    path = _path(key)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            value = tuple(data[f"arr_{i}"] for i in range(len(data.files)))
        os.utime(path)  # recently used: pruned last
        return value
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None  # damaged or foreign: computed again and rewritten


def _to_disk(key: tuple, value: tuple) -> None:
    path = _path(key)
    if path is None:
        return

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as handle:
            np.savez(handle, *value)

    try:
        write_atomic(path, write)
        _prune(path.parent)
    except OSError:
        pass  # a read-only or full cache folder only costs the recomputation


def _prune(folder: Path) -> None:
    """Delete the least recently used cache files until the rest fit in DISK_LIMIT."""
    entries = []
    for path in folder.glob("*.npz"):
        try:
            stat = path.stat()
        except OSError:
            continue  # removed meanwhile by another process
        entries.append((stat.st_mtime, stat.st_size, path))
    total = sum(size for _, size, _ in entries)
    for _, size, path in sorted(entries):
        if total <= DISK_LIMIT:
            break
        path.unlink(missing_ok=True)
        total -= size
