"""Everything that touches the world: the MuJoCo simulation (:mod:`.sim`), the Dynamixel
driver (:mod:`.dynamixel`), the virtual servo bus (:mod:`.virtual`), streaming
(:mod:`.stream`) and recording (:mod:`.record`).

Importing it changes nothing in the process: the command line chooses MuJoCo's headless
OpenGL backend (``MUJOCO_GL``) before MuJoCo is first imported.
"""

if __name__ == "drivers":  # imported by the folder's own name (the repository root on sys.path)
    raise ImportError(f"import inbetween.{__name__}, not {__name__}: the folder is the source "
                      "of inbetween's package, and a second copy would have other classes")

from .errors import DriverError, DriverTimeout

__all__ = ["DriverError", "DriverTimeout"]
