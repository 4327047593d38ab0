"""drivers.stream._summary.summarise: the numbers against numpy done by hand (percentiles,
achieved rate, RMS), exit codes and ok per ending, the one-line message, to_dict as JSON."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inbetween.drivers.stream import StreamFault, summarise

NAMES = ("a", "b")


def _summary(**over):
    rng = np.random.default_rng(0)
    jitter = list(rng.uniform(0.0, 0.002, 200))
    args = dict(
        names=NAMES, rate_hz=100.0, stop_reason="completed", jitter=jitter,
        send_times=list(10.0 + 0.01 * np.arange(201)), missed=3, soft_s=0.5, clip_s=1.5,
        err_sq=np.array([0.04, 0.0]), err_max=np.array([0.05, 0.0]), err_count=100,
        clamps=np.array([2, 0]), read_failures=1, faults=(), end_state="hold", end_ok=True,
        notes=("n1",), log_path=None,
    )
    args.update(over)
    return summarise(**args), args


def test_numbers_match_numpy():
    s, args = _summary()
    j_ms = np.array(args["jitter"]) * 1e3
    assert s.jitter_p50_ms == pytest.approx(np.median(j_ms))
    assert s.jitter_p99_ms == pytest.approx(np.percentile(j_ms, 99))
    assert s.jitter_max_ms == pytest.approx(j_ms.max())
    assert s.cycles == 201 and s.streamed_s == pytest.approx(2.0)
    assert s.achieved_rate_hz == pytest.approx(100.0)
    assert s.tracking_rms_rad == {"a": pytest.approx(0.02), "b": 0.0}
    assert s.tracking_max_rad == {"a": 0.05, "b": 0.0} and s.clamps == {"a": 2, "b": 0}
    assert s.ok and s.exit_code == 0 and s.missed_deadlines == 3
    assert s.message == ("201 cycles at 100.0 Hz, jitter p99 "
                         f"{s.jitter_p99_ms:.3f} ms, 3 missed deadlines, 2 clamps; arm left in hold")


def test_an_empty_run_has_no_rate_and_no_tracking():
    s, _ = _summary(jitter=[], send_times=[5.0], err_count=0)
    assert s.cycles == 1 and s.achieved_rate_hz == 0.0 and s.streamed_s == 0.0
    assert s.jitter_max_ms == 0.0
    assert all(math.isnan(v) for v in s.tracking_rms_rad.values())


@pytest.mark.parametrize(
    "stop_reason, end_ok, ok, exit_code",
    [("completed", True, True, 0), ("completed", False, False, 1), ("fault", True, False, 1),
     ("interrupted", True, False, 130), ("interrupted", False, False, 130)],
)
def test_ok_and_exit_code_per_ending(stop_reason, end_ok, ok, exit_code):
    s, _ = _summary(stop_reason=stop_reason, end_ok=end_ok)
    assert (s.ok, s.exit_code) == (ok, exit_code)


def test_a_fault_is_the_message_and_to_dict_is_json():
    fault = StreamFault("silent", "servo ID 2 (b) did not answer", servo_id=2, joint="b", cycle=42)
    s, _ = _summary(stop_reason="fault", faults=(fault,))
    assert s.message == "stopped at cycle 42: servo ID 2 (b) did not answer"
    d = json.loads(json.dumps(s.to_dict()))
    assert d["faults"] == [{"kind": "silent", "message": "servo ID 2 (b) did not answer",
                            "servo_id": 2, "joint": "b", "cycle": 42}]
    assert d["message"] == s.message and d["notes"] == ["n1"] and d["ok"] is False
    s, _ = _summary(stop_reason="interrupted", end_state="limp")
    assert s.message == "interrupted after 201 cycles; arm left in limp"
