"""``inbetween play --latency-ms`` and ``--max-outage-ms``, ``inbetween record --latency-ms`` and
``--max-outage-ms`` (500 ms by default: the arm is limp):
each reaches the driver and the stream (the note of the allowance given; the stop after a
silent servo comes as many cycles in a row as the outage allows), and a bad value is one
line, exit 2."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

import inbetween.play as play_module
import inbetween.record as record_module
from inbetween.cli import main
from inbetween.drivers.dynamixel import DynamixelArm
from inbetween.drivers.virtual import Fault

CLIP = """
arm = "desk6"
fps = 100
duration_s = {duration}

[tracks.base_yaw]
keys = [[0.0, 0], [{duration}, 4]]
"""


def _clip(tmp_path, duration: float = 0.3):  # noqa: ANN001, ANN202
    path = tmp_path / "clip.toml"
    path.write_text(CLIP.format(duration=duration))
    return str(path)


def _buses(monkeypatch, module) -> list:  # noqa: ANN001
    """The virtual buses ``module.virtual_serial`` builds from now on, in order."""
    real, buses = module.virtual_serial, []

    def keeping(*args, **kw):  # noqa: ANN002, ANN003, ANN202
        ser = real(*args, **kw)
        buses.append(ser.bus)
        return ser

    monkeypatch.setattr(module, "virtual_serial", keeping)
    return buses


def _after_calls(n: int, act, progress=None):  # noqa: ANN001, ANN202
    """A stream progress callback that calls ``act()`` at its ``n``-th call (cycle), and
    passes every call on to ``progress``."""
    calls = [0]

    def counting(phase, elapsed_s, total_s):  # noqa: ANN001, ANN202
        calls[0] += 1
        if calls[0] == n:
            act()
        if progress is not None:
            progress(phase, elapsed_s, total_s)

    return counting


def test_latency_ms_is_the_read_allowance_and_the_default_is_measured(tmp_path, capsys):
    clip = _clip(tmp_path)
    assert main(["play", clip, "--rate", "200", "--latency-ms", "3", "--json"]) == 0
    notes = json.loads(capsys.readouterr().out)["stream"]["notes"]
    given = next(n for n in notes if "read deadline" in n)
    assert "allowance 3.00 ms beyond the wire (given)" in given
    assert main(["play", clip, "--rate", "200", "--json"]) == 0
    notes = json.loads(capsys.readouterr().out)["stream"]["notes"]
    measured = next(n for n in notes if "read deadline" in n)
    assert "round trip p50" in measured and "(given)" not in measured


@pytest.mark.parametrize(("option", "value", "words"), [
    ("--latency-ms", "0", "--latency-ms 0.0 outside (0, 1000] ms"),
    ("--latency-ms", "5000", "--latency-ms 5000.0 outside (0, 1000] ms"),
    ("--max-outage-ms", "0", "--max-outage-ms 0.0 must be positive"),
    ("--max-outage-ms", "-20", "--max-outage-ms -20.0 must be positive"),
])
def test_a_bad_value_is_one_line_and_exit_2(tmp_path, capsys, option, value, words):
    assert main(["play", _clip(tmp_path), option, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]


@pytest.mark.parametrize(("outage_ms", "in_a_row"), [(30, 5), (None, 19)])
def test_max_outage_ms_sets_how_soon_a_silent_servo_stops_the_stream(tmp_path, capsys,
                                                                    monkeypatch, outage_ms,
                                                                    in_a_row):
    """At 200 Hz a servo unread for 30 ms is 5 failed reads in a row (the default 100 ms:
    19): the stop says so, and the longest outage is that many reads. Servo 4 is unplugged
    at the stream's 100th cycle (by count: however slowly a busy machine gets there)."""
    buses = _buses(monkeypatch, play_module)
    real_stream = play_module.stream

    def unwatched(drv, trajectory, config, progress=None):  # noqa: ANN001, ANN202
        # No Bus Watchdog: a loaded machine may hold this process back 100 ms (a host
        # stall, which trips it: the watchdog tests cover that, it is not the point here).
        drv.config = replace(drv.config, watchdog_s=0)
        return real_stream(drv, trajectory, config, _after_calls(
            100, lambda: buses[0].inject(Fault("silent", servo_id=4)), progress))

    monkeypatch.setattr(play_module, "stream", unwatched)
    extra = [] if outage_ms is None else ["--max-outage-ms", str(outage_ms)]
    code = main(["play", _clip(tmp_path, 3.0), "--rate", "200", "--json", *extra])
    d = json.loads(capsys.readouterr().out)
    assert code == 1 and not d["ok"]
    fault = d["stream"]["faults"][0]
    assert fault["servo_id"] == 4 and f"{in_a_row} failed in a row" in fault["message"]
    # (in cycles: a loaded machine's stalls stretch the time between reads, not their count)
    assert d["stream"]["longest_outage_cycles"]["wrist_roll"] == in_a_row


def test_record_latency_ms_is_the_read_allowance(tmp_path, capsys):
    out = tmp_path / "take.csv"
    assert main(["record", str(out), "--rate", "100", "--duration", "0.3", "--latency-ms",
                 "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    notes = d["take"]["notes"]
    assert any("allowance 4.00 ms beyond the wire (given)" in n for n in notes), notes
    # every deadline of 0.3 s at 100 Hz is a sample, or counted as missed or skipped (a
    # busy machine's stalls cost samples, not the count)
    take = d["take"]
    assert take["samples"] + take["missed_deadlines"] + take["skipped_samples"] == 31
    assert take["samples"] > 0
    assert main(["record", str(out), "--latency-ms", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--latency-ms -1.0 outside (0, 1000] ms" in err[0]


@pytest.mark.parametrize(("outage_ms", "in_a_row"), [(50, 4), (None, 49)])
def test_record_max_outage_ms_sets_how_soon_a_silent_servo_ends_the_take(tmp_path, capsys,
                                                                        monkeypatch, outage_ms,
                                                                        in_a_row):
    """At 100 Hz a servo whose replies are all cut short, unread for 50 ms, is 4 samples in a
    row lost (the default 500 ms: 49, looser than play's 100 ms since the arm is limp); the
    take so far stays on disk: every sample taken before servo 3's replies were cut short
    (from the take's 60th sample on, by count: however slowly a busy machine gets there)."""
    buses = _buses(monkeypatch, record_module)
    real_take = record_module.record_take
    elapsed: list[float] = []   # each sample's time, as the take's progress tells it

    def cut_short(drv, path, config, progress=None):  # noqa: ANN001, ANN202
        def sampled(elapsed_s, total_s):  # noqa: ANN001, ANN202
            if elapsed_s > 0 and (not elapsed or elapsed_s != elapsed[-1]):
                elapsed.append(elapsed_s)
                if len(elapsed) == 60:
                    buses[0].inject(Fault("truncate", servo_id=3, keep_bytes=9))
            if progress is not None:
                progress(elapsed_s, total_s)

        return real_take(drv, path, config, progress=sampled)

    monkeypatch.setattr(record_module, "record_take", cut_short)
    # its pings are cut short too, which would name it silent at once: not the point here
    monkeypatch.setattr(DynamixelArm, "silent_ids", lambda self: ())
    out = tmp_path / "take.csv"
    extra = [] if outage_ms is None else ["--max-outage-ms", str(outage_ms)]
    code = main(["record", str(out), "--duration", "4", "--json", *extra])
    d = json.loads(capsys.readouterr().out)
    take = d["take"]
    assert code == 1 and not d["ok"] and take["fault_servo_id"] == 3, take["message"]
    assert f"{in_a_row} samples in a row lost" in take["fault"], take["fault"]
    assert take["samples"] == len(elapsed) == 60
    assert out.read_text().count("\n") == take["samples"] + 1
    assert main(["record", str(out), "--max-outage-ms", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--max-outage-ms 0.0 must be positive" in err[0]
