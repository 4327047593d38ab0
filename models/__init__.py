"""Built-in arm descriptions (MJCF + hardware maps) and the loader."""

from inbetween.models.hardware import (
    ARMS_DIR,
    HardwareMap,
    ServoModel,
    ServoSpec,
    load_hardware_map,
)
from inbetween.models.loader import builtin_arms, load_arm

__all__ = [
    "ARMS_DIR",
    "HardwareMap",
    "ServoModel",
    "ServoSpec",
    "builtin_arms",
    "load_arm",
    "load_hardware_map",
]
