"""Every example clip in examples/, read through the package (its data, as an installed wheel
gives it, complete with the arms it names), loads, plans on its arm and stays within the joint limits,
passes the simulation, and plans through ``inbetween plan`` to the same CSV as before the
package layout moved (issue 11)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from inbetween.cli import main
from inbetween.demo import EXAMPLES_DIR
from inbetween.drivers.sim import validate
from inbetween.models import load_arm
from inbetween.planner import load_clip, plan, plan_retimed

SOURCE = Path(__file__).resolve().parents[1] / "examples"
EXAMPLES = sorted(EXAMPLES_DIR.glob("*.toml"))

#: Every 10th row of ``inbetween plan examples/<clip> -o <clip>.csv`` (time and joint
#: angles) as planned when the layout moved to the inbetween namespace (issue 11): the move
#: changed where code lives, not a plan. Compared to 1e-9, not byte for byte: the last bits of
#: an IK solve differ between OpenBLAS's kernels for one CPU and another. A change to the
#: planner's numbers rewrites it on purpose (``python tests/test_examples.py``), in the
#: commit that says why.
REFERENCE_PLANS = Path(__file__).with_name("example_plans.npz")
REFERENCE_STRIDE = 10


def _planned_rows(path: Path, out: Path) -> tuple[list[str], np.ndarray]:
    """``(header, every REFERENCE_STRIDE-th row)`` of the CSV ``inbetween plan`` writes."""
    assert main(["plan", str(path), "-o", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    rows = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return header, rows[::REFERENCE_STRIDE]


def test_there_are_examples():
    assert EXAMPLES, f"{EXAMPLES_DIR} holds no clip"


def test_the_package_carries_every_file_of_examples():
    """pyproject's package-data patterns for inbetween.examples miss no file of examples/."""
    def files(root: Path) -> set[Path]:
        return {p.relative_to(root) for p in root.rglob("*")
                if p.is_file() and "__pycache__" not in p.parts}

    assert files(SOURCE) - files(EXAMPLES_DIR) == set()


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_plans_within_limits(path):
    clip = load_clip(path)
    arm = load_arm(clip.arm, ee=clip.ee, relative_to=path.parent)
    traj = plan(clip, arm)
    assert traj.duration == pytest.approx(clip.length_s)
    assert np.all(traj.q >= arm.lower - 1e-9) and np.all(traj.q <= arm.upper + 1e-9)
    # Something moves: an example that holds still shows nothing.
    assert np.ptp(traj.q, axis=0).max() > 0.1


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_is_within_the_servos_limits_and_passes_the_simulation(path):
    clip = load_clip(path)
    arm = load_arm(clip.arm, ee=clip.ee, relative_to=path.parent)
    traj, timing = plan_retimed(clip, arm, strict=True)  # refuses if any limit is exceeded
    assert timing.ok and not timing.stretches
    report = validate(arm, traj)
    assert report.ok, report.summary()


def test_every_example_has_a_reference_plan():
    with np.load(REFERENCE_PLANS) as ref:
        assert sorted(ref.files) == sorted(f"{p.stem}/{k}" for p in EXAMPLES for k in ("header", "rows"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_plans_as_before_the_move(path, tmp_path, capsys):
    header, rows = _planned_rows(path, tmp_path / f"{path.stem}.csv")
    with np.load(REFERENCE_PLANS) as ref:
        assert header == list(ref[f"{path.stem}/header"])
        np.testing.assert_allclose(rows, ref[f"{path.stem}/rows"], rtol=0, atol=1e-9)


if __name__ == "__main__":   # rewrite the reference plans (a planner change, on purpose)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        planned = {p.stem: _planned_rows(p, Path(tmp) / f"{p.stem}.csv") for p in EXAMPLES}
    np.savez_compressed(REFERENCE_PLANS, **{f"{stem}/{k}": v for stem, (header, rows) in planned.items()
                                            for k, v in (("header", np.array(header)), ("rows", rows))})
    print(f"wrote {REFERENCE_PLANS}: {len(planned)} clips")
