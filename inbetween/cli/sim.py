"""``inbetween sim CLIP --report DIR``: plan a clip, validate it in MuJoCo, write report.json."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ._shared import add_clip_arguments, plan_clip, print_json

if TYPE_CHECKING:
    from inbetween.drivers.sim import SimResult
    from inbetween.planner import Arm

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="plan a clip and validate it in MuJoCo (report.json)")
    add_clip_arguments(p)
    p.add_argument("--report", type=Path, required=True, help="folder for report.json")
    p.add_argument("--plot", action="store_true", help="also write validation.png")
    p.add_argument("--video", nargs="?", const=True, metavar="FILE.mp4",
                   help="also render the run offscreen as an H.264 MP4: DIR/motion.mp4, or "
                        "FILE.mp4 when given")
    p.add_argument("--gif", action="store_true",
                   help="also render motion.gif (offscreen; some 30 times the MP4's size)")
    p.add_argument("--video-size", metavar="WxH",
                   help="frame size of --video and --gif, pixels (640x480 for the MP4, "
                        "480x360 for the GIF)")
    p.add_argument("--view", action="store_true", help="play the run in MuJoCo's viewer")
    p.add_argument("--payload-kg", type=float, default=0.0, metavar="KG",
                   help="what if: a point mass carried at the end effector (kg)")
    p.add_argument("--payload-at", type=_xyz, default=(0.0, 0.0, 0.0), metavar="X,Y,Z",
                   help="where the payload sits in the end-effector frame, m (0,0,0)")
    p.add_argument("--supply-v", type=float, metavar="V",
                   help="what if: the servos' supply voltage (their datasheet's stall torque "
                        "and speed at that voltage; needs a hardware map)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def _xyz(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--payload-at {text!r}: expected x,y,z in metres "
                                         f"(e.g. 0,0,0.02)") from None
    return x, y, z


def run(args: argparse.Namespace) -> int:
    from inbetween.drivers import DriverError
    from inbetween.drivers.sim import SimConfig, check_display, check_video_path, parse_frame_size
    from inbetween.planner import PlannerError
    from inbetween.sim import run_sim

    if args.view:
        check_display()
    # The pictures' options are checked before anything is planned, simulated or written.
    if isinstance(args.video, str):
        check_video_path(args.video, label="--video")
    size_px = None
    if args.video_size is not None:
        size_px = parse_frame_size(args.video_size, label="--video-size")
        if args.video is None and not args.gif:
            raise DriverError(f"--video-size {args.video_size}: sizes the --video or --gif "
                              f"output; add one of them")
    if not (args.payload_kg >= 0 and args.payload_kg < float("inf")):
        raise PlannerError(f"--payload-kg {args.payload_kg:g}: must be a mass >= 0 kg")
    _, arm, traj = plan_clip(args, fit_must_pass=False)
    config = SimConfig(payload_kg=args.payload_kg, payload_at_m=args.payload_at)
    report, files = run_sim(arm, traj, args.report, config=config, plot=args.plot, gif=args.gif,
                            video=False if args.video is None else args.video,
                            video_size_px=size_px, supply_v=args.supply_v,
                            on_result=_viewer if args.view else None)
    if args.json:
        print_json({**report.to_dict(), "files": [str(f) for f in files]})
    else:
        print(f"simulated {args.clip} on {arm.name}: {traj.duration:.3f} s")
        print(report.summary())
        for f in files:
            print(f"wrote {f}")
    return 0 if report.ok else 1


def _viewer(arm: Arm, result: SimResult) -> None:
    from inbetween.drivers.sim import view

    print("playing the run in the viewer; close its window to finish", file=sys.stderr)
    view(arm, result)
