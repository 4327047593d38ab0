"""Stream a trajectory to an arm on a bus (:class:`~drivers.bus.BusArm`) in real time.

Cycle ``k`` is due at ``t0 + k / rate`` on ``time.monotonic`` (absolute deadlines: an
early or late cycle does not shift the ones after it); the loop sleeps until about a
millisecond before the deadline, then spins. The trajectory is sampled at the *actual*
send time, so a late cycle sends the pose that is due then, not a stale one. A cycle that
falls more than a period behind skips the deadlines it missed (counted) instead of
bunching up.

Before the clip, a soft start reads the present pose and moves to the clip's first pose
with a quintic smoothstep at a fraction of the velocity limits: the arm never jumps.

Faults: a failed read is charged to the servo whose reading it cost and the stream goes
on within a budget (:mod:`drivers.stream._budget`): a servo failing
``max_consecutive_failures`` cycles in a row (by default what keeps it from going unread for
more than 100 ms) or more than ``max_failure_share`` of the last ``failure_window_s`` stops
the stream, never a count over the whole run. A hardware error (an Alert bit that the
servo's Hardware Error Status confirms; an Alert with a clean status is a bad reply, within
the budget), a tripped bus watchdog (the host stalled longer than the watchdog time: the
servo stopped and refuses goals; every tripped servo is named) or a servo that restarted
(its Realtime Tick began again: a brownout or a reboot left it with torque off) stops it
too; the arm is left in its end state and the summary says which servo and what happened.
Ctrl-C does the same, cleanly. Every cycle goes to a CSV log as it happens
(:mod:`drivers.stream._log`); a :class:`~drivers.stream._summary.StreamSummary` sums the run
up. The clock and the sleep are the arm's (:attr:`~drivers.bus.BusArm.clock`),
so a simulation runs the same loop in simulated time.
"""

from __future__ import annotations

import bisect
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from inbetween.drivers.bus import END_STATES, BusArm, Feedback, failure_kind, smooth_move
from inbetween.drivers.errors import DriverError
from inbetween.planner.trajectory import Trajectory

from ._budget import BudgetVerdict, FailureBudget, default_max_consecutive, window_cycles
from ._log import CycleLog
from ._summary import StreamFault, StreamSummary, summarise

__all__ = ["StreamProgress", "StreamConfig", "sleep_until", "stream"]

StreamProgress = Callable[[str, float, float], None]
"""``progress(phase, elapsed_s, total_s)``: phase ``"soft_start"`` or ``"clip"``."""



@dataclass(frozen=True)
class StreamConfig:
    """How to stream.

    Attributes:
        rate_hz: goal packets per second.
        feedback_every: read positions every k-th cycle (1 = every cycle).
        error_poll_s: read every servo's Hardware Error Status (and its Bus Watchdog, while
            armed: a tripped one stops the stream) once in this time, s (one servo at a
            time, one read, round robin; 0 = never);
            the Alert bit of each read's status bytes is checked every read regardless.
        soft_start_speed_fraction: fraction of each joint's velocity limit for the soft start.
        max_outage_s: the longest a servo may go without a good reading, s: it sets the
            default of ``max_consecutive_failures``.
        max_consecutive_failures: failed feedback cycles in a row of one servo that stop the
            stream (None: as many as keep an outage within ``max_outage_s`` at ``rate_hz``).
        failure_window_s: the sliding window over which ``max_failure_share`` is judged, s.
        max_failure_share: the share of the window's feedback cycles one servo may fail,
            0..1.
        spin_s: the last part of each wait is a busy spin this long, s (sleep overshoots).
        log_path: CSV log of every cycle (None = no log).
        log_flush_every: flush the log every this many cycles (fsync'd on stop).
        end_state: ``hold``, ``limp`` or ``home``; None = the driver's configured end state.
    """

    rate_hz: float = 100.0
    feedback_every: int = 1
    error_poll_s: float = 0.5
    soft_start_speed_fraction: float = 0.25
    max_outage_s: float = 0.1
    max_consecutive_failures: int | None = None
    failure_window_s: float = 1.0
    max_failure_share: float = 0.2
    spin_s: float = 0.001
    log_path: str | Path | None = None
    log_flush_every: int = 1
    end_state: str | None = None

    def __post_init__(self) -> None:
        if not (self.rate_hz > 0 and math.isfinite(self.rate_hz)):
            raise DriverError(f"stream config: rate_hz {self.rate_hz} must be positive")
        if self.feedback_every < 1 or self.log_flush_every < 1:
            raise DriverError("stream config: feedback_every and log_flush_every must be >= 1")
        if not 0 < self.soft_start_speed_fraction <= 1:
            raise DriverError(f"stream config: soft_start_speed_fraction "
                              f"{self.soft_start_speed_fraction} outside (0, 1]")
        if self.end_state is not None and self.end_state not in END_STATES:
            raise DriverError(f"stream config: end_state {self.end_state!r} not in {END_STATES}")
        if not self.max_outage_s > 0:
            raise DriverError(f"stream config: max_outage_s {self.max_outage_s} must be positive")
        if self.max_consecutive_failures is not None and self.max_consecutive_failures < 1:
            raise DriverError(f"stream config: max_consecutive_failures "
                              f"{self.max_consecutive_failures} must be >= 1")
        if not (self.failure_window_s > 0 and 0 <= self.max_failure_share <= 1):
            raise DriverError(f"stream config: failure_window_s {self.failure_window_s} must be "
                              f"positive and max_failure_share {self.max_failure_share} in 0..1")

    @property
    def consecutive_limit(self) -> int:
        """``max_consecutive_failures``, or its default from ``max_outage_s``."""
        if self.max_consecutive_failures is not None:
            return self.max_consecutive_failures
        return default_max_consecutive(self.max_outage_s, self.rate_hz, self.feedback_every)


def sleep_until(deadline_s: float, spin_s: float, clock: Callable[[], float] = time.monotonic,
                sleep: Callable[[float], None] = time.sleep) -> float:
    """Sleep until ``spin_s`` before ``deadline_s`` (both s on ``clock``), then spin to it
    (a sleep overshoots by up to a scheduler tick); returns ``clock()`` at the deadline.

    Args:
        deadline_s: when to return, s on ``clock``.
        spin_s: the last part of the wait spent spinning, s.
        clock: the time source, s (default ``time.monotonic``).
        sleep: sleeps for a number of s (default ``time.sleep``).
    Returns:
        ``clock()`` when it first reads at or after ``deadline_s``, s.
    """
    wait = deadline_s - clock() - spin_s
    if wait > 0:
        sleep(wait)
    while (now := clock()) < deadline_s:
        pass
    return now


def _reorder(traj: Trajectory, names: tuple[str, ...]) -> Trajectory:
    if traj.joint_names == names:
        return traj
    missing = [n for n in names if n not in traj.joint_names]
    if missing:
        raise DriverError(f"trajectory has no column for joint(s) {', '.join(missing)}")
    cols = [traj.joint_names.index(n) for n in names]
    return Trajectory(traj.t, traj.q[:, cols], traj.qd[:, cols], traj.qdd[:, cols], names)


class _PositionLookup:
    """``Trajectory.at_time`` positions for one scalar time at a fraction of its cost: the
    same cubic Hermite segments, their power-basis coefficients precomputed once."""

    def __init__(self, traj: Trajectory) -> None:
        t, q, v = traj.t, traj.q, traj.qd
        self.t = t.tolist()
        self.last = q[-1].copy()
        if len(self.t) < 2:
            self.coef = np.zeros((0, 4, q.shape[1]))
            return
        h = np.diff(t)[:, None]
        q0, q1, v0, v1 = q[:-1], q[1:], h * v[:-1], h * v[1:]
        self.coef = np.stack([q0, v0, 3 * (q1 - q0) - 2 * v0 - v1, 2 * (q0 - q1) + v0 + v1], 1)

    def __call__(self, t_s: float) -> np.ndarray:
        t = self.t
        if t_s >= t[-1] or len(t) < 2:
            return self.last.copy()  # a single sample is held at all times
        i = max(0, min(bisect.bisect_right(t, t_s) - 1, len(t) - 2))
        u = max(0.0, (t_s - t[i]) / (t[i + 1] - t[i]))
        c = self.coef[i]
        return c[0] + u * (c[1] + u * (c[2] + u * c[3]))


class _Run:
    """The state of one stream; its methods are the pieces of the loop."""

    def __init__(self, arm: BusArm, config: StreamConfig) -> None:
        self.arm, self.cfg = arm, config
        n = len(arm.ids)
        self.budget = self.new_budget(math.nan)
        self.failures = 0
        self.faults: list[StreamFault] = []
        self.failure_notes: list[str] = []
        self.polled = 0
        self._kind = ["silent"] * n      # what each servo's last failure was
        self._what = [""] * n
        self._none = np.zeros(n, dtype=bool)
        self.last_sent_s = math.nan   # when the host last sent goals, s (the arm's clock)
        self.longest_gap_s = 0.0      # the longest the host went without sending, s
        self.gap_cycle = -1           # the cycle that ended that gap

    def sent(self, now_s: float, cycle: int) -> None:
        """The host sent this cycle's goals at ``now_s`` (s): the gaps the watchdog sees."""
        gap = now_s - self.last_sent_s
        if gap > self.longest_gap_s:
            self.longest_gap_s, self.gap_cycle = gap, cycle
        self.last_sent_s = now_s

    def who_was_late(self) -> str:
        """Whether the host or the bus was late, in words, for a tripped watchdog: the host
        knows when it sent; a gap shorter than the watchdog means the bus (or the far end of
        its port: a descheduled server, a stalled adapter) held the instructions back."""
        wd_s = self.arm.watchdog_ms / 1e3
        gap_ms = self.longest_gap_s * 1e3
        if self.longest_gap_s > wd_s:
            return (f"the host was late: it sent nothing for {gap_ms:.0f} ms before cycle "
                    f"{self.gap_cycle}")
        return (f"the host was not late (its goals at most {gap_ms:.0f} ms apart): the bus "
                f"or the far end of its port held them back")

    def new_budget(self, t0_s: float) -> FailureBudget:
        """A fresh budget whose servos were last read at ``t0_s``, s."""
        cfg = self.cfg
        return FailureBudget(
            len(self.arm.ids), cfg.consecutive_limit,
            window_cycles(cfg.failure_window_s, cfg.rate_hz, cfg.feedback_every),
            cfg.max_failure_share, t0_s)

    def _fault(self, kind: str, message: str, servo_id: int | None, cycle: int) -> None:
        joint = self.arm.joint_of(servo_id) if servo_id in self.arm.ids else None
        self.faults.append(StreamFault(kind, message, servo_id, joint, cycle))

    def _note(self, cycle: int, what: str) -> None:
        self.failures += 1
        if len(self.failure_notes) < 5:
            self.failure_notes.append(f"cycle {cycle}: retried after: {what}")

    def _over(self, verdict: BudgetVerdict | None, cycle: int) -> bool:
        """Record the fault of a servo over its budget; True when there is one."""
        if verdict is None:
            return False
        arm, k = self.arm, verdict.index
        servo_id = arm.ids[k]
        kind, what = self._kind[k], self._what[k]
        if kind == "bus":  # a lost combined reply names nobody: ask each servo
            silent = arm.silent_ids()
            if silent:
                servo_id, kind = silent[0], "silent"
                what = (f"servo ID {servo_id} (joint {arm.joint_of(servo_id)}) does not answer "
                        f"a ping")
            else:
                kind = "corrupt"
        if verdict.why == "consecutive":
            ms = verdict.consecutive * self.cfg.feedback_every / self.cfg.rate_hz * 1e3
            budget = f"{verdict.consecutive} failed in a row, about {ms:.0f} ms unread"
        else:
            budget = (f"{verdict.in_window} of the last {self.budget.window} reads failed, "
                      f"more than {self.cfg.max_failure_share:.0%}")
        self._fault(kind, f"{what} ({budget})", servo_id, cycle)
        return True

    def present_pose(self) -> Feedback | None:
        """The present pose from two agreeing reads (the soft start begins there); None (and
        a fault) if it cannot be read."""
        arm = self.arm
        try:
            return arm.read_state_confirmed()
        except DriverError as e:
            last = arm.last_feedback
            alert = "hardware error" in str(e)
            servo_id = last.failed_id if last is not None and not alert else None
            if alert and last is not None and last.alert_ids:
                servo_id = last.alert_ids[0]
            self._fault("hardware" if alert else "silent", str(e), servo_id, -1)
            return None

    def check_feedback(self, fb: Feedback, cycle: int, now: float) -> bool:
        """Judge one read; True when the stream must stop."""
        arm = self.arm
        if fb.restarted_ids:   # its RAM is back to the initial values: torque off, no setup
            for i in fb.restarted_ids:
                self._fault("restarted", f"servo ID {i} (joint {arm.joint_of(i)}) restarted "
                            f"(its Realtime Tick began again from 0): its torque is off and "
                            f"its settings are the initial ones", i, cycle)
            return True
        if fb.ok:
            self.budget.cycle(self._none, now)
            return False
        failed = np.isin(arm.ids, fb.missing_ids)
        bad: tuple[int, ...] = ()
        if fb.alert_ids:
            stop, bad = self.hardware_fault(fb.alert_ids, cycle)
            if stop:
                return True
        status = (fb.error > 0) & ~failed
        failed |= status
        kind = failure_kind(fb.result)
        message = fb.message(arm.joint_names)
        for k in np.flatnonzero(failed).tolist():
            self._kind[k], self._what[k] = kind, message
        for i in bad:   # the Alert bits that the servos' status does not confirm
            k = arm.ids.index(i)
            self._kind[k] = "status"
            self._what[k] = (f"servo ID {i} (joint {arm.joint_of(i)}): an Alert bit with a "
                             f"clean Hardware Error Status (a bad reply)")
        if fb.failed_id is None and fb.missing_ids:
            for k in np.flatnonzero(failed).tolist():
                self._kind[k] = "bus"
        elif fb.failed_id is not None:  # name the servo the read failed at, not a bystander
            k = arm.ids.index(fb.failed_id)
            for b in np.flatnonzero(failed).tolist():
                if b != k:
                    self._kind[b], self._what[b] = self._kind[k], self._what[k]
        self._note(cycle, message)
        verdict = self.budget.cycle(failed, now)
        if verdict is not None and fb.failed_id is not None:
            # Every servo of a rejected read goes over at once: name the one it failed at.
            verdict = self.budget.verdict_of(arm.ids.index(fb.failed_id)) or verdict
        return self._over(verdict, cycle)

    def hardware_fault(self, ids: tuple[int, ...], cycle: int) -> tuple[bool, tuple[int, ...]]:
        """Read the Hardware Error Status of each of ``ids`` (Alert bits seen); record a
        hardware fault of each whose status says so. ``(stop, bad replies)``: the servos
        whose status reads 0 sent an Alert bit that was not theirs (a bad reply)."""
        arm = self.arm
        faulted, clean = {}, []
        for i in ids:
            try:
                bits = arm.hardware_error(i)
            except DriverError as e:
                faulted[i] = f"unreadable ({e})"
                continue
            if bits:
                faulted[i] = arm.describe_hardware_error(bits)
            else:
                clean.append(i)
        for i, what in faulted.items():
            self._fault("hardware", arm.hardware_fault_text(i, what), i, cycle)
        return bool(faulted), tuple(clean)

    def poll(self, cycle: int) -> bool:
        """Read the next servo's Hardware Error Status and, while armed, its Bus Watchdog
        (round robin: one short read a time keeps every cycle's cost bounded); True when the
        stream must stop. A tripped watchdog is looked for on every other servo too, so that
        the stop names each one that stopped."""
        arm = self.arm
        servo_id = arm.ids[self.polled % len(arm.ids)]
        self.polled += 1
        try:
            bits, tripped = arm.health(servo_id)
        except DriverError as e:
            k = arm.ids.index(servo_id)
            self._kind[k], self._what[k] = "silent", str(e)
            self._note(cycle, str(e))
            return self._over(self.budget.extra(k), cycle)
        if bits:
            return self.hardware_fault((servo_id,), cycle)[0]
        if not tripped:
            return False
        # The servo stopped and refuses goals: streaming on would be blind. After a host
        # stall every servo's watchdog has likely tripped: name each.
        found = [servo_id]
        for other in arm.ids:
            if other == servo_id:
                continue
            try:
                if arm.health(other)[1]:
                    found.append(other)
            except DriverError:
                continue
        late = self.who_was_late()
        for i in sorted(found, key=arm.ids.index):
            self._fault("watchdog", f"{arm.watchdog_fault_text(i)}; {late}", i, cycle)
        return True


def stream(
    arm: BusArm,
    trajectory: Trajectory,
    config: StreamConfig | None = None,
    progress: StreamProgress | None = None,
) -> StreamSummary:
    """Soft-start to the trajectory's first pose, then stream it at ``config.rate_hz``.

    ``arm`` must be open and prepared (torque on). The trajectory's columns are matched to
    ``arm.joint_names`` by name. Never raises for a bus fault or Ctrl-C: the summary says
    what happened (``ok``, ``stop_reason`` ``completed``/``fault``/``interrupted``,
    ``faults``, ``exit_code`` 0 / 1 / 130) and the arm is left in the end state. Time is the
    arm's clock (``arm.clock``, ``arm.sleep``).

    Args:
        arm: an open, prepared arm.
        trajectory: the plan (``t`` s, ``q`` rad ``(n, n_joints)``), any column order.
        config: rate, feedback, fault budget, log and end state (default ``StreamConfig()``).
        progress: called every cycle as ``progress(phase, elapsed_s, total_s)``.
    Returns:
        the run in numbers: rate, jitter, tracking error (rad), clamps, failures per servo
        and the longest outage, faults, end state.
    """
    cfg = config or StreamConfig()
    traj = _reorder(trajectory, arm.joint_names)
    names = arm.joint_names
    n = len(names)
    run = _Run(arm, cfg)
    period = 1.0 / cfg.rate_hz
    poll_every = (max(1, round(cfg.error_poll_s * cfg.rate_hz / n))
                  if cfg.error_poll_s > 0 else 0)
    log = CycleLog(cfg.log_path, names, cfg.log_flush_every) if cfg.log_path else None
    jitter: list[float] = []
    send_times: list[float] = []
    err_sq = np.zeros(n)
    err_max = np.zeros(n)
    err_count = 0
    missed = 0
    stop_reason = "completed"
    soft_s = 0.0
    t_first, t_last = traj.t[0], traj.t[-1]
    clamps_before = arm.clamp_counts.copy()
    notes: list[str] = []
    if arm.cycle is not None and cfg.rate_hz > arm.cycle.max_rate_hz:
        notes.append(f"{cfg.rate_hz:g} Hz is above the {arm.cycle.max_rate_hz:.0f} Hz at which "
                     f"this port's cycles fit their period: cycles will run late")
    spin, clock, sleep = cfg.spin_s, arm.clock, arm.sleep
    k = 0
    now = clock()
    try:
        if arm.config.watchdog_s > 0:
            arm.arm_watchdog()
        fb = run.present_pose()
        arm.pace(cfg.rate_hz)
        if fb is not None:
            run.budget = run.new_budget(fb.time_s)
            q_first = np.clip(traj.q[0], arm.lower, arm.upper)
            soft_s, soft_at = smooth_move(fb.position_rad, q_first, arm.velocity_limit,
                                          cfg.soft_start_speed_fraction)
            total = soft_s + (t_last - t_first)
            at_time = _PositionLookup(traj)
            sent = fb.position_rad  # where the arm is before the first goal
            t0 = clock()
            while True:
                deadline = t0 + k * period
                now = sleep_until(deadline, spin, clock, sleep)
                s = now - t0
                if s < soft_s:
                    phase, t_clip = "soft_start", math.nan
                    q = soft_at(s)
                else:
                    phase = "clip"
                    t_clip = min(t_first + s - soft_s, t_last)
                    q = at_time(t_clip)
                previous = sent
                try:
                    sent = arm.write_goals(q)
                except DriverError as e:
                    run._note(k, str(e))
                    for j in range(n):
                        run._kind[j], run._what[j] = "write", str(e)
                    if run._over(run.budget.cycle(~run._none, now), k):
                        break
                    sent = q
                run.sent(now, k)
                jitter.append(now - deadline)
                send_times.append(now)
                measured = None
                stop = False
                if k % cfg.feedback_every == 0:
                    fb = arm.read_state()
                    stop = run.check_feedback(fb, k, fb.time_s)
                    if fb.ok:
                        measured = fb.position_rad
                        if phase == "clip":
                            # The read follows this cycle's write at once: the servo has had a
                            # period to reach the goal before it, not the one just sent.
                            e = np.abs(measured - previous)
                            err_sq += e * e
                            np.maximum(err_max, e, out=err_max)
                            err_count += 1
                    elif len(fb.missing_ids) < n:
                        measured = fb.position_rad   # the servos that answered (NaN: not)
                if not stop and poll_every and k % poll_every == poll_every - 1:
                    stop = run.poll(k)
                if log is not None:
                    log.write(k, phase, deadline - t0, s, t_clip, sent, measured, arm.last_clamped)
                if stop:
                    break
                if progress is not None:
                    progress(phase, min(s, total), total)
                if phase == "clip" and t_clip >= t_last:
                    break
                k += 1
                late = clock() - (t0 + k * period)
                if late > period:  # more than a period behind: skip the missed deadlines
                    skip = int(late / period)
                    missed += skip
                    k += skip
    except KeyboardInterrupt:
        stop_reason = "interrupted"
    except DriverError as e:
        run._fault("write", str(e), None, k)
    run.budget.close(clock())
    if run.faults:
        stop_reason = "fault"
    end_state = cfg.end_state or arm.config.end_state
    try:
        end = arm.finish(end_state)
        end_ok, end_notes = end.ok, end.notes
    except KeyboardInterrupt:
        end_ok, end_notes = False, ("interrupted again while reaching the end state",)
    if log is not None:
        log.close()
    return summarise(
        names, cfg.rate_hz, stop_reason, jitter, send_times, missed, soft_s,
        float(t_last - t_first), err_sq, err_max, err_count, arm.clamp_counts - clamps_before,
        run.failures, tuple(run.faults), end_state, end_ok,
        tuple(arm.notes) + tuple(notes) + tuple(run.failure_notes) + tuple(end_notes),
        str(log.path) if log is not None else None, budget=run.budget.summary(names))
