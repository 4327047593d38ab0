"""drivers.sim._plots: the validation and trajectory PNGs are written, sized and not blank."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tiny_arm import smooth_move, tiny_arm

from inbetween.drivers.errors import DriverError
from inbetween.drivers.sim import plot_trajectory, plot_validation, simulate


def _looks_like_a_plot(path: Path) -> np.ndarray:
    img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    assert img.shape[0] > 300 and img.shape[1] > 600
    assert img.std() > 10  # lines and text, not an empty canvas
    return img


def test_plot_validation_writes_one_png_with_a_row_per_joint(tmp_path: Path) -> None:
    arm = tiny_arm(tmp_path)
    traj = smooth_move([0, 0, 0], [1.5, -2.0, 2.0], 0.3)  # fails: the title says so
    path = plot_validation(arm, traj, simulate(arm, traj), tmp_path / "plots" / "v.png")
    img = _looks_like_a_plot(path)
    # red-dominant pixels: the simulated curves are drawn
    red = (img[..., 0] > 180) & (img[..., 1] < 90) & (img[..., 2] < 90)
    assert red.sum() > 500


def test_plot_trajectory_marks_keys(tmp_path: Path) -> None:
    arm = tiny_arm(tmp_path)
    traj = smooth_move([0, 0, 0], [0.5, -0.5, 0.5], 1.0)
    plain = _looks_like_a_plot(plot_trajectory(traj, arm, tmp_path / "a.png"))
    keyed = _looks_like_a_plot(plot_trajectory(
        traj, arm, tmp_path / "b.png", keys={"j1": ([0.0, 0.5, 1.0], [0.0, 0.25, 0.5])}))
    orange = lambda im: ((im[..., 0] > 220) & (im[..., 1] > 100) & (im[..., 1] < 160)  # noqa: E731
                         & (im[..., 2] < 60)).sum()
    assert orange(keyed) > orange(plain) + 30


def test_an_unwritable_path_is_a_driver_error(tmp_path: Path) -> None:
    arm = tiny_arm(tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(DriverError, match="file"):
        plot_trajectory(smooth_move([0, 0, 0], [0.1, 0, 0], 1.0), arm, tmp_path / "file" / "x.png")
