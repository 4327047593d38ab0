"""drivers.sim._plant: the incrementally stepped servo model behind the virtual bus (streamed
goals against the batched rollout, bus times in whole steps, torque off on a NaN goal)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tiny_arm import JOINTS, smooth_move, tiny_arm

from inbetween.drivers.errors import DriverError
from inbetween.drivers.sim import SimPlant, simulate
from inbetween.models import load_arm
from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory

BRISK = ([0, 0, 0], [0.0, -1.0, 1.0], 0.5)


@pytest.fixture
def arm(tmp_path: Path) -> Arm:
    return tiny_arm(tmp_path)


def test_infinite_goals_are_refused(arm: Arm) -> None:
    plant = SimPlant(arm)
    with pytest.raises(DriverError, match="j2"):
        plant.advance(0.0, np.array([0.0, np.inf, 0.0]))
    with pytest.raises(PlannerError, match="not finite"):
        Trajectory.from_positions([0, 1, 2], np.array([[0, 0, 0], [np.nan, 0, 0], [0, 0, 0]]),
                                  JOINTS)


def test_sim_plant_streamed_goals_match_the_rollout(arm: Arm) -> None:
    traj = smooth_move(*BRISK)
    result = simulate(arm, traj)
    plant = SimPlant(arm, q0=traj.q[0])
    assert plant.model.nu == 3 and plant.data.qpos.shape == (3,)
    period_s = 0.01  # a 100 Hz stream of goal positions
    times = np.arange(0.0, traj.duration + 0.3, period_s)
    goals = traj.at_time(times)[0]
    sim_q = []
    for t, g in zip(times, goals, strict=True):
        plant.advance(100.0 + t, g)  # bus clock: any origin
        sim_q.append(plant.position_rad)
    assert plant.time_s == pytest.approx(times[-1], abs=1e-3)
    ref = result.q[np.searchsorted(result.times_s, times - 1e-9)]
    assert np.abs(np.array(sim_q) - ref).max() < 0.03
    assert plant.effort_nm.shape == (3,) and plant.velocity_rad_s.shape == (3,)
    with pytest.raises(DriverError, match="time went back"):
        plant.advance(100.0, goals[0])


def test_sim_plant_takes_any_non_decreasing_bus_time_in_whole_steps(arm: Arm) -> None:
    plant = SimPlant(arm)
    dt = plant.model.opt.timestep
    plant.advance(5.0, np.zeros(3))
    # Times just past a half step, then a little later (the bus's instruction-end times and
    # the reads between them): once refused as "time went back".
    for frac in (0.6, 0.7, 0.7, 1.0, 1.2, 2.55, 2.6, 2.99, 3.0):
        plant.advance(5.0 + frac * dt, np.zeros(3))
        assert plant.time_s == pytest.approx(np.floor(frac + 1e-9) * dt, abs=1e-12)
        assert plant.time_s <= frac * dt + 1e-12
    plant.advance(5.0 + 1000.5 * dt, np.zeros(3))   # many steps, no drift from rounding
    assert round(plant.time_s / dt) == 1000
    with pytest.raises(DriverError, match="time went back"):
        plant.advance(5.0 + 1000.4 * dt, np.zeros(3))


def test_sim_plant_nan_goal_is_torque_off_and_the_shoulder_falls() -> None:
    desk6 = load_arm("desk6")
    plant = SimPlant(desk6)
    j = desk6.joint_names.index("shoulder_pitch")
    home = np.asarray(desk6.home, dtype=float)
    for k in range(100):                            # held at home for 0.2 s: it sags a little
        plant.advance(k * 0.002, home)
    held = plant.position_rad[j]
    assert abs(held - home[j]) < np.radians(5) and abs(plant.effort_nm[j]) > 0.1
    limp = home.copy()
    limp[j] = np.nan
    qs, vs = [], []
    for k in range(100, 350):                       # 0.5 s with the shoulder's torque off
        plant.advance(k * 0.002, limp)
        qs.append(plant.position_rad[j])
        vs.append(plant.velocity_rad_s[j])
        assert plant.effort_nm[j] == 0.0
    assert abs(qs[-1] - held) > np.radians(10)      # it fell
    others = [i for i in range(6) if i != j]
    assert np.abs(plant.position_rad[others] - home[others]).max() < np.radians(10)
    # Damped: the back-EMF damping keeps it slower than the motor's no-load speed.
    assert np.abs(vs).max() < 46 * 2 * np.pi / 60
    fallen = plant.position_rad[j]
    for k in range(350, 500):                       # torque on again, goal where it is
        g = home.copy()
        g[j] = fallen
        plant.advance(k * 0.002, g)
    assert abs(plant.position_rad[j] - fallen) < np.radians(5) and plant.effort_nm[j] != 0.0
