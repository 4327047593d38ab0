"""Recording an arm moved by hand (torque off): a take sampled at a steady rate, or poses.

:func:`record_take` samples every joint at ``RecordConfig.rate_hz`` into a CSV written as it
arrives (``t,<joints…>``, radians, the format of a planned trajectory); :func:`record_poses`
captures a key pose each time the user asks and writes a clip.

Modules behind this facade: ``_take``, ``_poses``.
"""

from ._poses import PosesResult, record_poses, terminal_events
from ._take import RecordConfig, TakeProgress, TakeSummary, go_limp, record_take

__all__ = [
    "PosesResult",
    "RecordConfig",
    "TakeProgress",
    "TakeSummary",
    "go_limp",
    "record_poses",
    "record_take",
    "terminal_events",
]
