"""inbetween.cli._shared: the raised priority of the servo commands is theirs alone."""

from __future__ import annotations

import os
import threading

import pytest

from inbetween.cli import _shared

pytestmark = pytest.mark.skipif(not hasattr(os, "sched_getscheduler"),
                                reason="Linux scheduling only")


def _where() -> tuple[int, int, int]:
    return os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, os.nice(0)


def test_the_priority_is_raised_in_the_block_and_put_back_after_it_for_every_thread():
    """A program that calls the commands in process (a test run, a user's script) must not
    stay above everything else once a command returns: the calling thread, and a thread
    started in the block that outlives it, are back where they were."""
    before = _where()
    started = threading.Event()
    finish = threading.Event()
    seen: dict[str, tuple[int, int, int]] = {}

    def worker() -> None:
        seen["in"] = _where()
        started.set()
        finish.wait(10.0)
        seen["after"] = _where()

    with _shared.raised_priority("play") as granted:
        inside = _where()
        t = threading.Thread(target=worker)
        t.start()
        assert started.wait(10.0)
    finish.set()
    t.join(10.0)
    assert _where() == before and seen["after"] == before
    if granted.startswith("real-time"):
        assert inside[0] == seen["in"][0] == os.SCHED_RR
        assert inside[1] == _shared.RT_PRIORITY
    elif granted.startswith("nice"):
        assert inside[2] == seen["in"][2] == _shared.NICE_BOOST
    else:
        assert inside == before


def test_where_raising_is_refused_one_line_says_so(monkeypatch, capsys):
    def refused(*_args: object) -> int:
        raise PermissionError("not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refused)
    monkeypatch.setattr(os, "nice", refused)
    with _shared.raised_priority("record") as granted:
        assert granted == "normal priority"
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["inbetween record: note: runs at normal priority (raising it is not "
                   "permitted here); on a busy machine its cycles may run late"]


def test_a_failing_command_puts_the_priority_back_too():
    before = _where()
    with pytest.raises(RuntimeError), _shared.raised_priority("bus"):
        raise RuntimeError("the command failed")
    assert _where() == before
