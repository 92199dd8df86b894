"""Reading input files with bounds: only regular files, and never more than a limit, so that a
device (``/dev/zero``), a FIFO or a huge file is refused at once instead of read whole."""

from __future__ import annotations

import os
import stat
from pathlib import Path


class NotRegular(OSError):
    """The path is not a regular file (a device, a FIFO, a socket or a folder)."""


class TooLarge(OSError):
    """The file holds more bytes than the reader's limit."""


def read_regular(path: str | Path, limit: int) -> bytes:
    """The bytes of the regular file at ``path``, at most ``limit`` of them (TooLarge beyond,
    NotRegular for anything but a regular file). The file is opened without blocking, so a
    FIFO with no writer does not hang the reader, and checked on the open descriptor."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise NotRegular(f"{str(path)!r} is not a regular file (a device, a FIFO or a folder)")
        chunks, total = [], 0
        while total <= limit:
            block = os.read(fd, min(2**20, limit + 1 - total))
            if not block:
                break
            chunks.append(block)
            total += len(block)
        if total > limit:
            raise TooLarge(f"{str(path)!r} holds more than {limit} bytes")
        return b"".join(chunks)
    finally:
        os.close(fd)


def is_regular(path: str | Path) -> bool:
    """Whether ``path`` names a regular file (following links), without opening it."""
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except OSError:
        return False
