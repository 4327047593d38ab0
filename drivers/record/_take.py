"""Motion capture on the servos: teach by demonstration (a take).

**A take** (:func:`record_take`): the arm goes limp (torque off) so a hand can move it;
the present positions of every servo are read in one Sync Read per sample at a steady rate
(absolute deadlines on the arm's clock, as in :mod:`drivers.stream`: a late sample does
not shift the ones after it), converted to radians through the hardware map, and each
sample goes to disk as it arrives: a CSV ``t,<joint names…>`` in seconds and radians, the
format of ``inbetween plan``'s output, so ``planner.Trajectory.load_csv`` reads a take.
The file is written by :class:`drivers.stream._log.RowLog` (header at once, whole rows
flushed every ``flush_s``, fsync at the end): a crash or Ctrl-C loses at most the last
``flush_s`` of samples and the file is always readable. A failed read is retried within
the sample (``retries``); a sample still lost is charged to the servos it lacked within the
stream's budget (:mod:`drivers.stream._budget`: ``max_consecutive_failures`` samples in a
row, by default what keeps a servo unread for at most ``max_outage_s``, or more than
``max_failure_share`` of the last ``failure_window_s``; never a count over the whole take,
so an hour's take with rare failures runs to its end). The limits are looser than a
stream's (half a second, half the window, against 100 ms and 20 %): the arm is limp, so a
gap costs samples, not safety, and a busy machine's stall must not end a performance that
cannot be repeated exactly. A servo that stays silent (no answer to a ping) ends the take
at once with a message that names it, and the samples so far stay in the file. A servo
that restarted (its Realtime Tick began again) gets its feedback mapping back and the take
goes on (a limp arm's torque is off anyway).

Teach by poses (:mod:`drivers.record._poses`) reads the arm through the same
:class:`PositionReader` after the same :func:`go_limp`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from inbetween.drivers.bus import RESULT_OK, BusArm
from inbetween.drivers.errors import DriverError
from inbetween.drivers.stream import (
    FailureBudget,
    RowLog,
    default_max_consecutive,
    sleep_until,
    window_cycles,
)

__all__ = [
    "PositionReader",
    "TakeProgress",
    "RecordConfig",
    "TakeSummary",
    "go_limp",
    "record_take",
    "take_row",
]

TakeProgress = Callable[[float, float], None]
"""``progress(elapsed_s, total_s)``; ``total_s`` is ``inf`` for a take without a duration."""


@dataclass(frozen=True)
class RecordConfig:
    """How to record a take.

    Attributes:
        rate_hz: samples per second.
        duration_s: the take's length, s; None: until ``stop()`` says so or Ctrl-C.
        retries: re-reads of one sample before it is lost.
        max_outage_s: the longest a servo may go without a sample, s: it sets the default of
            ``max_consecutive_failures`` (0.5: looser than a stream's 0.1, see above).
        max_consecutive_failures: lost samples in a row of one servo that end the take
            (None: as many as keep an outage within ``max_outage_s`` at ``rate_hz``).
        failure_window_s: the sliding window over which ``max_failure_share`` is judged, s.
        max_failure_share: the share of the window's samples one servo may lack, 0..1.
        flush_s: samples reach the disk at least this often, s.
        spin_s: the last part of each wait is a busy spin this long, s.
    """

    rate_hz: float = 100.0
    duration_s: float | None = None
    retries: int = 3
    max_outage_s: float = 0.5
    max_consecutive_failures: int | None = None
    failure_window_s: float = 1.0
    max_failure_share: float = 0.5
    flush_s: float = 0.05
    spin_s: float = 0.001

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise DriverError(f"record config: rate_hz {self.rate_hz} must be positive")
        if self.duration_s is not None and not (math.isfinite(self.duration_s)
                                                and self.duration_s > 0):
            raise DriverError(f"record config: duration_s {self.duration_s} must be positive")
        if self.retries < 0:
            raise DriverError(f"record config: retries {self.retries} must be >= 0")
        if not self.max_outage_s > 0:
            raise DriverError(f"record config: max_outage_s {self.max_outage_s} must be positive")
        if self.max_consecutive_failures is not None and self.max_consecutive_failures < 1:
            raise DriverError(f"record config: max_consecutive_failures "
                              f"{self.max_consecutive_failures} must be >= 1")
        if not (self.failure_window_s > 0 and 0 <= self.max_failure_share <= 1):
            raise DriverError(f"record config: failure_window_s {self.failure_window_s} must be "
                              f"positive and max_failure_share {self.max_failure_share} in 0..1")
        if not self.flush_s > 0:
            raise DriverError(f"record config: flush_s {self.flush_s} must be positive")


@dataclass(frozen=True)
class TakeSummary:
    """A take in numbers. Times in s unless the name says ms.

    ``stop_reason``: ``completed`` (the duration ran out), ``stopped`` (``stop()`` said so),
    ``interrupted`` (Ctrl-C) or ``fault`` (``fault`` says what; ``fault_servo_id`` names the
    servo when one can be named). ``t0_s``: the clock's time (``time.monotonic()`` unless
    a simulation gave the arm its own) of the first deadline (time 0 of the file).
    ``jitter_*_ms``: read time minus deadline. ``skipped_samples``: samples lost to failed
    reads while every servo still answered (the take goes on).

    Attributes:
        ok: the take ended as asked (``completed`` or ``stopped``).
        stop_reason: why it ended (above).
        path: the CSV written.
        joint_names: the columns after ``t``, in the arm's order.
        samples: rows written.
        duration_s: time of the last row, s (0 without rows).
        rate_hz, achieved_rate_hz: the scheduled sample rate and the one achieved, Hz.
        jitter_p99_ms, jitter_max_ms: read-time jitter, 99th percentile and maximum, ms.
        missed_deadlines: deadlines skipped because a sample ran more than a period late.
        read_failures: failed reads over the take.
        t0_s: time 0 of the file (above), s.
        skipped_samples: samples lost (above).
        fault: one line on what stopped the take, when ``stop_reason`` is ``fault``.
        fault_servo_id: the bus ID of the servo at fault, if one can be named.
        notes: what did not go to plan, one line each.
        failures_by_joint: samples lost per joint (the servos a lost sample lacked).
        longest_outage_s: the longest time a joint went without a sample, per joint, s.
    """

    ok: bool
    stop_reason: str
    path: str
    joint_names: tuple[str, ...]
    samples: int
    duration_s: float
    rate_hz: float
    achieved_rate_hz: float
    jitter_p99_ms: float
    jitter_max_ms: float
    missed_deadlines: int
    read_failures: int
    t0_s: float
    skipped_samples: int = 0
    fault: str | None = None
    fault_servo_id: int | None = None
    notes: tuple[str, ...] = ()
    failures_by_joint: dict[str, int] = field(default_factory=dict)
    longest_outage_s: dict[str, float] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        return {"completed": 0, "stopped": 0, "interrupted": 130}.get(self.stop_reason, 1)

    @property
    def message(self) -> str:
        """One line: how the take ended and where it is."""
        kept = f"{self.samples} samples ({self.duration_s:.2f} s) in {self.path}"
        if self.fault:
            return f"take stopped: {self.fault}; kept {kept}"
        if self.stop_reason == "interrupted":
            return f"take interrupted; kept {kept}"
        return (f"recorded {kept} at {self.achieved_rate_hz:.1f} Hz, jitter p99 "
                f"{self.jitter_p99_ms:.3f} ms, {self.missed_deadlines} missed deadlines")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["joint_names"], d["notes"] = list(self.joint_names), list(self.notes)
        d["message"], d["exit_code"] = self.message, self.exit_code
        return d


class PositionReader:
    """Reads the arm's positions with retries; charges lost samples to a failure budget
    (:class:`~drivers.stream._budget.FailureBudget`); names a silent servo."""

    def __init__(self, arm: BusArm, config: RecordConfig,
                 clock: Callable[[], float]) -> None:
        self.arm, self.cfg, self.clock = arm, config, clock
        self.budget = self.new_budget(math.nan)
        self.failures = 0
        self.alerted: set[int] = set()
        self.notes: list[str] = []
        self.fault: str | None = None
        self.fault_id: int | None = None
        self.skipped = 0

    def new_budget(self, t0_s: float) -> FailureBudget:
        """A fresh budget whose servos were last read at ``t0_s``, s (NaN: outages before a
        first sample are not timed)."""
        cfg = self.cfg
        consecutive = cfg.max_consecutive_failures or default_max_consecutive(
            cfg.max_outage_s, cfg.rate_hz, 1)
        return FailureBudget(len(self.arm.ids), consecutive,
                             window_cycles(cfg.failure_window_s, cfg.rate_hz, 1),
                             cfg.max_failure_share, t0_s)

    def read(self) -> tuple[float, np.ndarray] | None:
        """``(read time, positions rad (n_joints,))``; None when the sample is lost: then
        :attr:`fault` is set if the take must stop (a servo no longer answers a ping, or
        the budget is spent), else the sample is only skipped (every servo still answers:
        the reads lost a race with the port's timeout, e.g. on a loaded host)."""
        arm = self.arm
        fb = None
        for _ in range(self.cfg.retries + 1):
            t = self.clock()
            fb = arm.read_state()
            for i in fb.restarted_ids:   # torque was off anyway: map its feedback again
                self.notes.append(f"servo ID {i} (joint {arm.joint_of(i)}) restarted (its "
                                  f"Realtime Tick began again); its feedback was set up again")
                try:
                    arm.restore_read(i)
                except DriverError as e:
                    self.notes.append(str(e))
            q = fb.position_rad
            if fb.result == RESULT_OK and np.all(np.isfinite(q)):
                # A limp arm's positions are good even when a servo raises its Alert (a
                # hardware error stops the motor, not the encoder): say so once per servo.
                for i in set(fb.alert_ids) - self.alerted:
                    self.alerted.add(i)
                    self.notes.append(f"servo ID {i} (joint {arm.joint_of(i)}) reports a "
                                      "hardware error; its positions are still recorded")
                self.budget.cycle(np.zeros(len(arm.ids), dtype=bool), t)
                return t, q
            self.failures += 1
        assert fb is not None  # the loop ran: RecordConfig refuses retries < 0
        lacked = ~np.isfinite(fb.position_rad)
        if not lacked.any():   # a status error with data: every servo's reading is in doubt
            lacked[:] = True
        verdict = self.budget.cycle(lacked, self.clock())
        if verdict is not None:
            k = verdict.index
            rule = (f"{verdict.consecutive} samples in a row lost" if verdict.why == "consecutive"
                    else f"{verdict.in_window} of the last {self.budget.window} samples lost, "
                         f"more than {self.cfg.max_failure_share:.0%}")
            self.fault = (f"{arm.port_name}: servo ID {arm.ids[k]} (joint "
                          f"{arm.joint_names[k]}): {fb.message(arm.joint_names)} ({rule})")
            self.fault_id = arm.ids[k]
            return None
        silent = arm.silent_ids()
        for _ in range(2):   # a ping lost on its way is not a servo gone: ask again
            if silent:
                again = set(arm.silent_ids())
                silent = tuple(i for i in silent if i in again)
        if silent:
            self.skipped -= 1
            self.fault_id = silent[0]
            self.fault = (f"{arm.port_name}: servo ID {silent[0]} (joint "
                          f"{arm.joint_of(silent[0])}) stopped answering "
                          f"({self.cfg.retries + 1} reads in a row failed)")
        self.skipped += 1
        if not silent and len(self.notes) < 10:
            self.notes.append(f"a sample was skipped after {self.cfg.retries + 1} failed reads "
                              f"({fb.message(arm.joint_names)}); every servo answers a ping")
        return None


def go_limp(arm: BusArm) -> None:
    """Set the bus up as for streaming (``arm.prepare``: Return Delay Time from the driver
    config, the joint limits narrowed to the servos' own), then torque off. ``prepare``
    holds the present pose for a moment: the arm does not move, then it is free.

    Args:
        arm: an open arm; its ``notes`` get what the end report says.
    """
    arm.prepare()
    end = arm.finish("limp")
    arm.notes.extend(end.notes)


def take_row(t_s: float, q: np.ndarray) -> str:
    """One CSV row of a take: ``t_s`` (s), then the positions ``q`` (rad, ``(n_joints,)``)."""
    return f"{t_s:.6f}," + ",".join(f"{x:.9g}" for x in q.tolist())


def record_take(
    arm: BusArm,
    path: str | Path,
    config: RecordConfig | None = None,
    *,
    stop: Callable[[], bool] | None = None,
    progress: TakeProgress | None = None,
    clock: Callable[[], float] | None = None,
    sleep: Callable[[float], None] | None = None,
) -> TakeSummary:
    """Make ``arm`` limp and record its joints to ``path`` until the duration, ``stop()``
    (asked after every sample), a fault or Ctrl-C ends the take.

    ``arm`` must be open (scanned is wise); it is prepared as for streaming, then left limp
    (``arm.finish("limp")``: the watchdog cleared, torque off on every servo; a servo that
    cannot be set up is a fault of the take). The CSV has the header
    ``t,<arm.joint_names…>`` and one row per sample: time since the first deadline, s,
    then positions, rad. Never raises for a bus fault or Ctrl-C: the summary says.

    Args:
        arm: an open arm (left limp).
        path: the CSV to write (replaced if it exists).
        config: rate, duration, retries and flushing (default ``RecordConfig()``).
        stop: asked after every sample; True ends the take (``stopped``).
        progress: called after every sample as ``progress(elapsed_s, total_s)``.
        clock: the time source, s (default the arm's, ``arm.clock``: ``time.monotonic``
            unless a simulation gave it its own).
        sleep: sleeps for a number of s (default ``arm.sleep``).
    Returns:
        the take in numbers: samples, rate, jitter, failures, how it ended, where it is.
    """
    cfg = config or RecordConfig()
    clock = clock or arm.clock
    sleep = sleep or arm.sleep
    path = Path(path)
    period = 1.0 / cfg.rate_hz
    n_max = (None if cfg.duration_s is None
             else int(math.floor(cfg.duration_s * cfg.rate_hz + 1e-9)) + 1)
    total = cfg.duration_s if cfg.duration_s is not None else math.inf
    flush_every = max(1, int(cfg.flush_s * cfg.rate_hz))
    log = RowLog(path, ["t", *arm.joint_names], flush_every)
    reader = PositionReader(arm, cfg, clock)
    jitter: list[float] = []
    t_last = 0.0
    missed = 0
    stop_reason = "completed"
    spin = cfg.spin_s
    k = 0
    try:
        go_limp(arm)
    except DriverError as e:
        reader.fault = str(e)
        n_max = 0
    except KeyboardInterrupt:   # Ctrl-C during the setup: no take, a clean summary
        stop_reason = "interrupted"
        n_max = 0
    arm.pace(cfg.rate_hz)
    t0 = clock()
    reader.budget = reader.new_budget(t0)
    try:
        while n_max is None or k < n_max:
            deadline = t0 + k * period
            sleep_until(deadline, spin, clock, sleep)
            got = reader.read()
            if got is None and reader.fault is not None:
                stop_reason = "fault"
                break
            if got is not None:
                t_read, q = got
                t_last = t_read - t0
                jitter.append(t_read - deadline)
                log.write_row(take_row(t_last, q))
            if progress is not None:
                progress(t_last, total)
            if stop is not None and stop():
                stop_reason = "stopped"
                break
            k += 1
            late = clock() - (t0 + k * period)
            if late > period:  # more than a period behind: skip the missed deadlines
                skip = int(late / period)
                if n_max is not None:  # but never the last: the take spans its duration
                    skip = max(0, min(skip, n_max - 1 - k))
                missed += skip
                k += skip
    except KeyboardInterrupt:
        stop_reason = "interrupted"
    except DriverError as e:  # the port itself failed (unplugged adapter)
        reader.fault = str(e)
    finally:
        log.close()
    if reader.fault is not None:
        stop_reason = "fault"
    reader.budget.close(clock())
    budget = reader.budget.summary(arm.joint_names)
    n = log.rows
    j_ms = np.array(jitter) * 1e3 if jitter else np.zeros(1)
    return TakeSummary(
        ok=stop_reason in ("completed", "stopped"),
        stop_reason=stop_reason,
        path=str(path),
        joint_names=tuple(arm.joint_names),
        samples=n,
        duration_s=t_last if n else 0.0,
        rate_hz=cfg.rate_hz,
        achieved_rate_hz=(n - 1) / t_last if n > 1 and t_last > 0 else 0.0,
        jitter_p99_ms=float(np.percentile(j_ms, 99)),
        jitter_max_ms=float(j_ms.max()),
        missed_deadlines=missed,
        read_failures=reader.failures,
        t0_s=t0,
        skipped_samples=reader.skipped,
        fault=reader.fault if stop_reason == "fault" else None,
        fault_servo_id=reader.fault_id if stop_reason == "fault" else None,
        notes=tuple(arm.notes + reader.notes),
        failures_by_joint=budget["failures"],
        longest_outage_s=budget["longest_outage_s"],
    )
