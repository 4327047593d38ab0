"""inbetween's planner: the pure-numpy math from keys to a joint trajectory.

``load_clip(path)`` reads a clip file, ``plan(clip, arm)`` samples it into a
:class:`Trajectory` (``plan_retimed`` also stretches time where a servo limit would be
exceeded); ``planner.ik.solve`` is the inverse kinematics. Recorded takes are cleaned with
``clean_take`` and reduced to keys with ``reduce_keys``; motions are mixed with
``pose_blend``, ``additive_layer``, ``crossfade`` and ``loop_motion``.
"""

if __name__ == "planner":  # imported by the folder's own name (the repository root on sys.path)
    raise ImportError(f"import inbetween.{__name__}, not {__name__}: the folder is the source "
                      "of inbetween's package, and a second copy would have other classes")

from inbetween.planner.arm import Arm
from inbetween.planner.blend import additive_layer, crossfade, loop_motion, to_trajectory
from inbetween.planner.cleanup import CleanupResult, clean_take
from inbetween.planner.clipfile import load_clip, loads_clip, save_clip
from inbetween.planner.errors import PlannerError
from inbetween.planner.keyframes import (
    Clip,
    EaseSpan,
    EffectorKey,
    EffectorTrack,
    Key,
    Pose,
    Track,
    WeightTrack,
)
from inbetween.planner.pipeline import clip_motion, plan, plan_retimed
from inbetween.planner.pose_blend import pose_blend
from inbetween.planner.reduce import ReductionResult, reduce_keys
from inbetween.planner.timing import LimitReport, RetimeResult, check_limits, retime
from inbetween.planner.trajectory import Trajectory

__all__ = [
    "Arm",
    "CleanupResult",
    "Clip",
    "EaseSpan",
    "EffectorKey",
    "EffectorTrack",
    "Key",
    "LimitReport",
    "PlannerError",
    "Pose",
    "ReductionResult",
    "RetimeResult",
    "Track",
    "Trajectory",
    "WeightTrack",
    "additive_layer",
    "check_limits",
    "clean_take",
    "clip_motion",
    "crossfade",
    "load_clip",
    "loads_clip",
    "loop_motion",
    "plan",
    "plan_retimed",
    "pose_blend",
    "reduce_keys",
    "retime",
    "save_clip",
    "to_trajectory",
]
