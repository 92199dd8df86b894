"""Long set-ups say what they do, while they do it; quick ones pass silently."""

import logging
import time

import pytest

from pantosim import _notes


def test_a_slow_block_is_announced_while_it_runs_then_timed(monkeypatch, caplog):
    monkeypatch.setattr(_notes, "SLOW_SECONDS", 0.05)
    with caplog.at_level(logging.INFO, logger="pantosim"), _notes.noted("the modes", afterwards="; cached"):
        time.sleep(0.5)
        during = [record.getMessage() for record in caplog.records]
    assert during == ["computing the modes ..."]  # said before the block ended
    assert caplog.records[-1].getMessage().startswith("computed the modes in 0.")
    assert caplog.records[-1].getMessage().endswith("s; cached")


def test_a_quick_block_passes_silently(monkeypatch, caplog):
    monkeypatch.setattr(_notes, "SLOW_SECONDS", 5.0)
    with caplog.at_level(logging.INFO, logger="pantosim"), _notes.noted("the modes"):
        pass
    time.sleep(0.05)
    assert not caplog.records


def test_a_block_that_fails_is_not_said_to_have_computed(monkeypatch, caplog):
    monkeypatch.setattr(_notes, "SLOW_SECONDS", 0.0)
    with caplog.at_level(logging.INFO, logger="pantosim"), pytest.raises(ZeroDivisionError), _notes.noted("the modes"):
        time.sleep(0.05)
        1 / 0  # noqa: B018
    assert not any(record.getMessage().startswith("computed") for record in caplog.records)
