"""A stream in numbers: what stopped it (:class:`StreamFault`) and how it went
(:class:`StreamSummary`: rate, jitter, missed deadlines, tracking error, clamps, failures
per servo and the longest outage, faults, end state), summed up by :func:`summarise` from
what :func:`drivers.stream.stream` counted.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ._budget import BudgetSummary

__all__ = ["StreamFault", "StreamSummary", "summarise"]


@dataclass(frozen=True)
class StreamFault:
    """What stopped a stream: ``kind`` is ``silent``, ``corrupt``, ``mismatch`` (replies
    that answered other requests), ``hardware``, ``watchdog``, ``restarted`` (a servo's
    Realtime Tick began again: it rebooted, torque off), ``status`` or ``write``;
    ``servo_id``/``joint`` are None when no single servo can be named.

    Attributes:
        kind: the kind of fault (above).
        message: one human line: which servo and what happened.
        servo_id: the bus ID of the servo at fault, if one can be named.
        joint: that servo's joint.
        cycle: the cycle it happened in (-1: before the first, reading the present pose).
    """

    kind: str
    message: str
    servo_id: int | None = None
    joint: str | None = None
    cycle: int = -1


@dataclass(frozen=True)
class StreamSummary:
    """The run in numbers. Times in s unless the name says ms; tracking errors in rad.

    ``jitter_*_ms``: send time minus deadline over every cycle. ``missed_deadlines``:
    deadlines skipped because a cycle ran more than a period late. ``tracking_*_rad``:
    per joint over the clip's feedback cycles, the measured position minus the goal sent a
    cycle before (the read follows each write at once, so that is the goal the servo has had
    a period to reach).
    ``clamps``: cycles in which each joint's goal was clamped to its limits.

    Attributes:
        ok: the clip completed and the end state was reached.
        stop_reason: ``completed``, ``fault`` or ``interrupted`` (Ctrl-C).
        rate_hz, achieved_rate_hz: the scheduled rate and the one achieved, Hz.
        cycles: goals sent (soft start included).
        soft_start_s, clip_duration_s: durations of the soft start and the clip, s.
        streamed_s: first to last send time, s.
        jitter_p50_ms, jitter_p95_ms, jitter_p99_ms, jitter_max_ms: send-time jitter
            percentiles and maximum, ms.
        missed_deadlines: deadlines skipped (above).
        tracking_rms_rad, tracking_max_rad: ``{joint: error}``, rad (NaN without feedback).
        clamps: ``{joint: cycles clamped}``.
        read_failures: failed exchanges with the servos over the run.
        failures_by_joint: ``{joint: failed readings}`` of each joint's servo.
        longest_outage_cycles: ``{joint: feedback cycles}``: the longest run of failed
            readings in a row.
        longest_outage_s: ``{joint: s}``: the longest time from a good reading to the next
            (to the end of the stream if none came).
        peak_failure_share: ``{joint: share}``: the largest share of failed readings in any
            window of the failure budget (0..1).
        faults: what stopped the stream (empty unless ``stop_reason`` is ``fault``), one per
            servo named.
        end_state, end_ok: the end state asked for (``hold``, ``limp``, ``home``) and whether
            the arm was left in it.
        notes: what did not go to plan, one line each.
        log_path: the cycle log written, if any.
        exit_code: 0 (completed), 1 (a fault, or a clip completed but the end state not
            reached) or 130 (interrupted).
    """

    ok: bool
    stop_reason: str
    rate_hz: float
    achieved_rate_hz: float
    cycles: int
    soft_start_s: float
    clip_duration_s: float
    streamed_s: float
    jitter_p50_ms: float
    jitter_p95_ms: float
    jitter_p99_ms: float
    jitter_max_ms: float
    missed_deadlines: int
    tracking_rms_rad: dict[str, float]
    tracking_max_rad: dict[str, float]
    clamps: dict[str, int]
    read_failures: int
    faults: tuple[StreamFault, ...]
    end_state: str
    end_ok: bool
    notes: tuple[str, ...] = ()
    log_path: str | None = None
    exit_code: int = field(default=0)
    failures_by_joint: dict[str, int] = field(default_factory=dict)
    longest_outage_cycles: dict[str, int] = field(default_factory=dict)
    longest_outage_s: dict[str, float] = field(default_factory=dict)
    peak_failure_share: dict[str, float] = field(default_factory=dict)

    @property
    def message(self) -> str:
        """One line: how it ended (every fault that stopped it)."""
        if self.faults:
            return (f"stopped at cycle {self.faults[0].cycle}: "
                    f"{'; '.join(f.message for f in self.faults)}")
        if self.stop_reason == "interrupted":
            return f"interrupted after {self.cycles} cycles; arm left in {self.end_state}"
        return (f"{self.cycles} cycles at {self.achieved_rate_hz:.1f} Hz, jitter p99 "
                f"{self.jitter_p99_ms:.3f} ms, {self.missed_deadlines} missed deadlines, "
                f"{sum(self.clamps.values())} clamps; arm left in {self.end_state}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["faults"] = [asdict(f) for f in self.faults]
        d["notes"] = list(self.notes)
        d["message"] = self.message
        return d


def summarise(
    names: tuple[str, ...], rate_hz: float, stop_reason: str, jitter: list[float],
    send_times: list[float], missed: int, soft_s: float, clip_s: float, err_sq: np.ndarray,
    err_max: np.ndarray, err_count: int, clamps: np.ndarray, read_failures: int,
    faults: tuple[StreamFault, ...], end_state: str, end_ok: bool, notes: tuple[str, ...],
    log_path: str | None, *, budget: BudgetSummary | None = None,
) -> StreamSummary:
    """Sum a stream up.

    Args:
        names: the joints, in the order of every ``(n_joints,)`` array.
        rate_hz: the scheduled rate.
        stop_reason: ``completed``, ``fault`` or ``interrupted``.
        jitter: send time minus deadline per cycle, s; send_times: ``time.monotonic`` per
            cycle, s; missed: deadlines skipped.
        soft_s, clip_s: durations of the soft start and the clip, s.
        err_sq, err_max, err_count: per joint the sum of squared and the largest tracking
            errors (rad², rad) over ``err_count`` clip feedback cycles.
        clamps: cycles with a clamped goal per joint, ``(n_joints,)``.
        read_failures, faults: failed exchanges counted; what stopped the stream.
        end_state, end_ok: the end state asked for and whether it was reached.
        notes: what did not go to plan; log_path: the cycle log written, if any.
        budget: ``FailureBudget.summary(names)``: per joint ``failures``, ``longest_run``,
            ``longest_outage_s``, ``peak_share`` (None: all zero).
    Returns:
        the run's summary, ``ok`` when it completed and the end state was reached.
    """
    j_ms = np.array(jitter) * 1e3 if jitter else np.zeros(1)
    p50, p95, p99 = (float(x) for x in np.percentile(j_ms, [50, 95, 99]))
    span = send_times[-1] - send_times[0] if len(send_times) > 1 else 0.0
    rms = np.sqrt(err_sq / err_count) if err_count else np.full(len(names), math.nan)
    exit_code = {"completed": 0, "fault": 1, "interrupted": 130}[stop_reason]
    b = budget or {key: dict.fromkeys(names, 0) for key in
                   ("failures", "longest_run", "longest_outage_s", "peak_share")}
    return StreamSummary(
        ok=stop_reason == "completed" and end_ok,
        stop_reason=stop_reason,
        rate_hz=rate_hz,
        achieved_rate_hz=(len(send_times) - 1) / span if span > 0 else 0.0,
        cycles=len(send_times),
        soft_start_s=soft_s,
        clip_duration_s=clip_s,
        streamed_s=span,
        jitter_p50_ms=p50, jitter_p95_ms=p95, jitter_p99_ms=p99, jitter_max_ms=float(j_ms.max()),
        missed_deadlines=missed,
        tracking_rms_rad={n: float(v) for n, v in zip(names, rms, strict=True)},
        tracking_max_rad={n: float(v) for n, v in zip(names, err_max, strict=True)},
        clamps={n: int(c) for n, c in zip(names, clamps, strict=True)},
        read_failures=read_failures,
        faults=faults,
        end_state=end_state,
        end_ok=end_ok,
        notes=notes,
        log_path=log_path,
        exit_code=exit_code if end_ok or exit_code else 1,
        failures_by_joint={n: int(v) for n, v in b["failures"].items()},
        longest_outage_cycles={n: int(v) for n, v in b["longest_run"].items()},
        longest_outage_s={n: float(v) for n, v in b["longest_outage_s"].items()},
        peak_failure_share={n: float(v) for n, v in b["peak_share"].items()},
    )
