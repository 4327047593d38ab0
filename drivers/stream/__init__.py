"""Streaming a trajectory to an arm at a steady rate, and the log and summary of a stream.

:func:`stream` soft-starts from where the arm is, sends a goal every period, reads feedback
round-robin, stops safely on a fault and leaves the arm in its end state; every cycle goes
to a :class:`CycleLog` as it happens and the run ends in a :class:`StreamSummary`.
:class:`RowLog` is the append-only CSV both streaming and recording write.

Modules behind this facade: ``_stream`` (the loop), ``_budget`` (failures per servo, in a
row and in a sliding window), ``_log`` (CSV logs), ``_summary``.
"""

from ._budget import BudgetVerdict, FailureBudget, default_max_consecutive, window_cycles
from ._log import CycleLog, RowLog, read_log
from ._stream import StreamConfig, StreamProgress, sleep_until, stream
from ._summary import StreamFault, StreamSummary, summarise

__all__ = [
    "BudgetVerdict",
    "CycleLog",
    "FailureBudget",
    "RowLog",
    "StreamConfig",
    "StreamFault",
    "StreamProgress",
    "StreamSummary",
    "default_max_consecutive",
    "read_log",
    "sleep_until",
    "stream",
    "summarise",
    "window_cycles",
]
