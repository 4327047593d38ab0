"""Everything that touches the world: the MuJoCo simulation (:mod:`.sim`), the Dynamixel
driver (:mod:`.dynamixel`), the virtual servo bus (:mod:`.virtual`), streaming
(:mod:`.stream`) and recording (:mod:`.record`).

Importing it changes nothing in the process: the command line chooses MuJoCo's headless
OpenGL backend (``MUJOCO_GL``) before MuJoCo is first imported.
"""

from .errors import DriverError, DriverTimeout

__all__ = ["DriverError", "DriverTimeout"]
