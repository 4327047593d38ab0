"""inbetween: keyframe animation for physical servo arms.

The animator keys the motion; inbetween draws every frame between the keys, checks in MuJoCo
that real servos can follow it, and streams it to Dynamixel servos::

    import inbetween

    arm = inbetween.load_arm("desk6")
    clip = inbetween.load_clip("examples/wave.toml")
    traj = inbetween.plan(clip, arm)             # a Trajectory: t, q, qd, qdd
    report = inbetween.validate(arm, traj)       # report.ok, report.checks
    ik = inbetween.solve_ik(arm, world_from_target)

The layers underneath: :mod:`inbetween.planner` (the math, numpy only),
:mod:`inbetween.models` (arms and hardware maps), :mod:`inbetween.drivers` (simulation, the
Dynamixel driver, the virtual bus, streaming, recording); :mod:`inbetween.cli` is the
command line. ``docs/architecture.md`` in the repository maps them.
"""

from __future__ import annotations

import importlib
from pkgutil import extend_path

# From the repository's root (the cwd first on sys.path: ``python -m inbetween`` there), this
# file is the checkout's inbetween/, which holds only the application: the layers are the
# folders beside it, mapped under inbetween by pyproject's package-dir. extend_path adds the
# installed package's directory (the editable install's link tree, a wheel), where they are;
# in an installed package it adds nothing. Static tools (jedi) read this line the same way.
__path__ = extend_path(__path__, __name__)
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from inbetween.drivers import DriverError
    from inbetween.drivers.sim import validate
    from inbetween.models import load_arm, load_hardware_map
    from inbetween.planner import Arm, Clip, PlannerError, Trajectory, load_clip, plan
    from inbetween.planner.ik import solve as solve_ik

__all__ = [
    "Arm",
    "Clip",
    "DriverError",
    "PlannerError",
    "Trajectory",
    "load_arm",
    "load_clip",
    "load_hardware_map",
    "plan",
    "solve_ik",
    "validate",
]

# Each name is imported on first use: importing the package imports neither MuJoCo nor the
# rest of the layers, so the command line (inbetween.cli, inside this package) can choose
# MuJoCo's OpenGL backend before MuJoCo is first imported.
_HOMES = {
    "Arm": ("inbetween.planner", "Arm"),
    "Clip": ("inbetween.planner", "Clip"),
    "DriverError": ("inbetween.drivers", "DriverError"),
    "PlannerError": ("inbetween.planner", "PlannerError"),
    "Trajectory": ("inbetween.planner", "Trajectory"),
    "load_arm": ("inbetween.models", "load_arm"),
    "load_clip": ("inbetween.planner", "load_clip"),
    "load_hardware_map": ("inbetween.models", "load_hardware_map"),
    "plan": ("inbetween.planner", "plan"),
    "solve_ik": ("inbetween.planner.ik", "solve"),
    "validate": ("inbetween.drivers.sim", "validate"),
}


def __getattr__(name: str) -> Any:
    try:
        module, attribute = _HOMES[name]
    except KeyError:
        raise AttributeError(f"module 'inbetween' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
