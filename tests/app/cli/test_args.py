"""inbetween.cli, the pieces its commands share: the clip options (``--arm``, ``--retime``,
``--map``) as ``_plan_clip`` carries them out for ``plan``, ``sim`` and ``play``, and the
``--ids`` parser."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from inbetween.cli import main
from inbetween.cli._shared import add_clip_arguments, parse_ids, plan_clip
from inbetween.models import load_arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory

FAST = 'arm = "desk6"\nfps = 100\n[tracks.base_yaw]\nkeys = [[0, 0], [0.3, 90], [1.0, 90]]\n'
FLOOR = ('arm = "desk6"\nfps = 100\n[tracks.shoulder_pitch]\nkeys = [[0, 20], [2.0, 95]]\n'
         '[tracks.elbow_pitch]\nkeys = [[0, 70], [2.0, 100]]\n')


@pytest.fixture
def fast(tmp_path: Path) -> Path:
    (tmp_path / "fast.toml").write_text(FAST)
    return tmp_path / "fast.toml"


# -- parse_ids, add_clip_arguments + plan_clip directly --------------------------------------

@pytest.mark.parametrize(("text", "ids"), [("1-6", [1, 2, 3, 4, 5, 6]), ("1,3,5", [1, 3, 5]),
                                           ("7", [7]), ("0-1,252", [0, 1, 252])])
def test_parse_ids_reads_ranges_and_lists(text, ids):
    assert parse_ids(text) == ids


@pytest.mark.parametrize(("text", "words"), [("a-3", "--ids: cannot read 'a-3'"),
                                             ("1,,2", "--ids: cannot read ''"),
                                             ("250-253", "--ids 250-253: IDs must lie in 0..252"),
                                             ("5-1", "--ids 5-1: IDs must lie in 0..252")])
def test_parse_ids_refuses_in_one_line_naming_ids(text, words):
    with pytest.raises(argparse.ArgumentTypeError) as e:
        parse_ids(text)
    assert str(e.value).startswith(words) and "\n" not in str(e.value)


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_clip_arguments(p)
    return p.parse_args(list(argv))


def test_plan_clip_plans_on_the_arm_the_clip_names(tmp_path):
    clip = tmp_path / "c.toml"
    clip.write_text('arm = "desk6"\n[tracks.base_yaw]\nkeys = [[0, 0], [1, 30]]\n')
    loaded, arm, traj = plan_clip(_args(str(clip)))
    assert arm.name == "desk6" and loaded.arm == "desk6"
    assert traj.joint_names == arm.joint_names and traj.t[-1] == pytest.approx(1.0)
    assert traj.q[-1, arm.joint_names.index("base_yaw")] == pytest.approx(math.radians(30))
    with pytest.raises(SystemExit):   # argparse refuses an unknown --retime mode
        _args(str(clip), "--retime", "sometimes")


def test_plan_clip_names_the_clip_file_when_its_own_arm_is_unknown(tmp_path):
    clip = tmp_path / "c.toml"
    clip.write_text('arm = "no_such_arm"\n[tracks.base_yaw]\nkeys = [[0, 0], [1, 30]]\n')
    with pytest.raises(PlannerError) as e:
        plan_clip(_args(str(clip)))
    assert str(e.value).startswith(f"{clip}: ") and "no_such_arm" in str(e.value)


# -- --retime local / strict ---------------------------------------------------------------

def test_retime_strict_refuses_a_clip_too_fast_for_the_servos(tmp_path, capsys):
    clip = tmp_path / "fast.toml"
    clip.write_text(FAST)
    assert main(["plan", str(clip), "-o", str(tmp_path / "f.csv"), "--retime", "strict"]) == 2
    err = capsys.readouterr().err.strip()
    assert "of base_yaw reaches" in err and "limit" in err and "strict timing refuses" in err
    assert len(err.splitlines()) == 1


def test_retime_local_stretches_the_fast_stretch_and_says_so(tmp_path, capsys):
    clip = tmp_path / "fast.toml"
    clip.write_text(FAST)
    out = tmp_path / "f.csv"
    assert main(["plan", str(clip), "-o", str(out), "--retime", "local"]) == 0
    assert "slowed 0.00-0.30 s by" in capsys.readouterr().err
    traj = Trajectory.load_csv(out)
    assert traj.duration > 1.0
    assert np.max(np.abs(np.diff(traj.q[:, 0]) / np.diff(traj.t))) <= 4.82



# -- --retime fit of plan, sim and play -----------------------------------------------------

def test_sim_fails_a_fast_clip_and_passes_it_fitted(tmp_path: Path, fast: Path, capsys) -> None:
    assert main(["sim", str(fast), "--report", str(tmp_path / "plain")]) == 1
    assert main(["sim", str(fast), "--report", str(tmp_path / "local"), "--retime", "local"]) == 1
    capsys.readouterr()
    assert main(["sim", str(fast), "--report", str(tmp_path / "fit"), "--retime", "fit"]) == 0
    err = capsys.readouterr().err
    assert "retime: fit to the servos: ok in 2 round(s), limits derated: base_yaw" in err
    assert "retime: round 1: effort 4.1 N·m on base_yaw" in err
    assert "retime: slowed 0.00-0.30 s by" in err
    assert json.loads((tmp_path / "fit" / "report.json").read_text())["ok"] is True


def test_sim_fit_into_the_floor_writes_the_failing_report(tmp_path: Path, capsys) -> None:
    clip = tmp_path / "floor.toml"
    clip.write_text(FLOOR)
    assert main(["sim", str(clip), "--report", str(tmp_path / "r"), "--retime", "fit"]) == 1
    assert "ground_contact fails between floor and" in capsys.readouterr().err
    checks = json.loads((tmp_path / "r" / "report.json").read_text())["checks"]
    assert not next(c for c in checks if c["name"] == "ground_contact")["passed"]


def test_plan_and_play_refuse_a_fit_that_fails(tmp_path: Path, capsys) -> None:
    clip = tmp_path / "floor.toml"
    clip.write_text(FLOOR)
    for argv in (["plan", str(clip), "-o", str(tmp_path / "t.csv")], ["play", str(clip)]):
        assert main([*argv, "--retime", "fit"]) == 2
        last = capsys.readouterr().err.splitlines()[-1]
        assert last.startswith(f"inbetween {argv[0]}: error: {clip}: --retime fit: "
                               "ground_contact fails")
    assert not (tmp_path / "t.csv").exists()


def test_plan_writes_the_fitted_trajectory_and_play_streams_it(tmp_path: Path, fast: Path,
                                                               capsys) -> None:
    out = tmp_path / "t.csv"
    assert main(["plan", str(fast), "-o", str(out), "--retime", "fit", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    t = np.loadtxt(out, delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == pytest.approx(summary["duration_s"]) and summary["duration_s"] > 1.3
    assert main(["play", str(fast), "--retime", "fit", "--json"]) == 0
    played = json.loads(capsys.readouterr().out)
    assert played["ok"] is True  # the fitted motion is what was streamed
    assert played["stream"]["clip_duration_s"] == pytest.approx(summary["duration_s"])



# -- --map ----------------------------------------------------------------------------------

def test_cli_plan_through_a_joint_map(tmp_path, capsys):
    clip = tmp_path / "c.toml"
    clip.write_text('arm = "desk6"\n[tracks.elbow_pitch]\nkeys = [[0, 0], [1, 40]]\n'
                    '[tracks.tool_roll]\nkeys = [[0, 0], [1, 90]]\n')
    jmap = tmp_path / "m.toml"
    jmap.write_text('[joints]\nelbow_pitch = "wrist_pitch"\ntool_roll = ""\n')
    out = tmp_path / "o.csv"
    assert main(["plan", str(clip), "--arm", "omx4", "--map", str(jmap), "-o", str(out)]) == 0
    traj = Trajectory.load_csv(out)
    assert traj.joint_names == load_arm("omx4").joint_names
    assert traj.q[-1, traj.joint_names.index("wrist_pitch")] == pytest.approx(math.radians(40))
    assert main(["plan", str(clip), "--arm", "omx4", "-o", str(out)]) == 2
    assert "tool_roll" in capsys.readouterr().err
