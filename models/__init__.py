"""Built-in arm descriptions (MJCF + hardware maps) and the loader."""

if __name__ == "models":  # imported by the folder's own name (the repository root on sys.path)
    raise ImportError(f"import inbetween.{__name__}, not {__name__}: the folder is the source "
                      "of inbetween's package, and a second copy would have other classes")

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
