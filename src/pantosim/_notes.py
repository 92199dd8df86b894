"""Long set-ups say what they do: a computation that runs past ``SLOW_SECONDS`` is announced on
the ``pantosim`` logger while it runs, and its duration when it ends. The command line shows
these INFO lines on a terminal (``note: ...``); ``--quiet`` and library users see nothing."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

LOG = logging.getLogger("pantosim")
SLOW_SECONDS = 1.0  # quicker computations pass silently


@contextmanager
def noted(what: str, *, afterwards: str = "") -> Iterator[None]:
    """Say "computing <what> ..." once the block has run SLOW_SECONDS, and "computed <what> in
    t s<afterwards>" when a block that slow ends (not when it raises)."""
    announce = threading.Timer(max(SLOW_SECONDS, 0.0), LOG.info, ("computing %s ...", what))
    announce.daemon = True
    announce.start()
    started = time.perf_counter()
    try:
        yield
    finally:
        announce.cancel()
    took = time.perf_counter() - started
    if took > SLOW_SECONDS:
        LOG.info("computed %s in %.1f s%s", what, took, afterwards)
