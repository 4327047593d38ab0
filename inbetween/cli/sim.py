"""``inbetween sim CLIP --report DIR``: plan a clip, validate it in MuJoCo, write report.json."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._shared import add_clip_arguments, plan_clip, print_json

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="plan a clip and validate it in MuJoCo (report.json)")
    add_clip_arguments(p)
    p.add_argument("--report", type=Path, required=True, help="folder for report.json")
    p.add_argument("--plot", action="store_true", help="also write validation.png")
    p.add_argument("--gif", action="store_true", help="also render motion.gif (offscreen)")
    p.add_argument("--view", action="store_true", help="play the run in MuJoCo's viewer")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def run(args: argparse.Namespace) -> int:
    from inbetween.drivers.sim import check_display
    from inbetween.sim import run_sim

    if args.view:
        check_display()
    _, arm, traj = plan_clip(args, fit_must_pass=False)
    report, files = run_sim(arm, traj, args.report, plot=args.plot, gif=args.gif,
                            on_result=_viewer if args.view else None)
    if args.json:
        print_json({**report.to_dict(), "files": [str(f) for f in files]})
    else:
        print(f"simulated {args.clip} on {arm.name}: {traj.duration:.3f} s")
        print(report.summary())
        for f in files:
            print(f"wrote {f}")
    return 0 if report.ok else 1


def _viewer(arm: object, result: object) -> None:
    from inbetween.drivers.sim import view

    print("playing the run in the viewer; close its window to finish", file=sys.stderr)
    view(arm, result)  # type: ignore[arg-type]
