"""The cycle log: every row readable, a torn last line dropped, nothing else lost."""

from __future__ import annotations

import math

import numpy as np

from inbetween.drivers.stream import CycleLog, read_log


def test_rows_round_trip(tmp_path):
    path = tmp_path / "log.csv"
    log = CycleLog(path, ("a", "b"), flush_every=1)
    log.write(0, "soft_start", 0.0, 0.0001, math.nan, np.array([0.1, -0.2]), None, None)
    log.write(1, "clip", 0.01, 0.0102, 0.0, np.array([0.3, 0.4]), np.array([0.29, 0.41]),
              np.array([False, True]))
    log.close()
    log.close()  # idempotent
    d = read_log(path)
    assert list(d["phase"]) == ["soft_start", "clip"]
    np.testing.assert_allclose(d["cmd_a"], [0.1, 0.3])
    assert math.isnan(d["meas_a"][0]) and d["meas_b"][1] == 0.41
    assert math.isnan(d["t_clip_s"][0]) and d["t_clip_s"][1] == 0.0
    assert d["clamped"] == ["", "b"]


def test_flushed_rows_survive_without_close_and_torn_line_is_dropped(tmp_path):
    path = tmp_path / "log.csv"
    log = CycleLog(path, ("a",), flush_every=1)
    for k in range(5):
        log.write(k, "clip", k * 0.01, k * 0.01, k * 0.01, np.array([k * 0.1]), None, None)
    # The process "dies": nothing closed; what is on disk is what a reader gets.
    text = path.read_text()
    assert len(read_log(path)["cycle"]) == 5
    path.write_text(text + "5,clip,0.05")  # a line torn mid-write
    assert list(read_log(path)["cycle"]) == [0, 1, 2, 3, 4]
    log.close()
