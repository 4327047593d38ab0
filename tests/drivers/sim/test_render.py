"""drivers.sim._render: headless frames of a tiny arm, the GIF's frame count, --view without display."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tiny_arm import smooth_move, tiny_arm

from inbetween.drivers.errors import DriverError
from inbetween.drivers.sim import _render as render
from inbetween.drivers.sim import simulate


@pytest.fixture
def run(tmp_path: Path):
    arm = tiny_arm(tmp_path)
    return arm, simulate(arm, smooth_move([0, 0, 0], [0.8, -1.0, 1.0], 0.3))


def test_frames_are_not_blank_and_show_the_path(run) -> None:
    arm, result = run
    frames = render.render_frames(arm, result, fps=10, width=160, height=120)
    assert len(frames) == len(render.frame_times(result, 10))
    first, last = (f.astype(float) for f in (frames[0], frames[-1]))
    assert first.shape == (120, 160, 3)
    assert first.std() > 5 and last.std() > 5
    assert np.abs(first - last).mean() > 0.5  # the arm moved between them
    orange = (last[..., 0] > 150) & (last[..., 1] > 80) & (last[..., 2] < 80)
    assert orange.sum() > 10  # the travelled end-effector path


def test_gif_has_one_frame_per_tick(run, tmp_path: Path) -> None:
    arm, result = run
    fps = 20
    path = render.render_gif(arm, result, tmp_path / "m.gif", fps=fps, width=160, height=120)
    duration = result.times_s[-1] - result.times_s[0]
    with Image.open(path) as im:
        assert im.n_frames == int(np.floor(duration * fps + 1e-9)) + 1
        assert im.size == (160, 120)
        assert im.info["duration"] == 50


def test_view_without_a_display_is_a_one_line_error(run, monkeypatch) -> None:
    arm, result = run
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if not render.has_display():
        with pytest.raises(DriverError, match="display") as e:
            render.view(arm, result)
        assert "\n" not in str(e.value)
