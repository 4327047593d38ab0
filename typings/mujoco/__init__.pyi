# A small local stub for the part of mujoco's Python bindings that this project uses.
#
# Why: the bindings are pybind11 extension modules (mujoco._structs, _functions, _enums, ...)
# re-exported by star imports and ship no .pyi, so a static checker sees none of
# mujoco.MjModel, mujoco.mj_forward, mujoco.mjtObj. Signatures follow the bindings' own
# docstrings (mujoco 3.1+). The structs' hundreds of array fields are typed by a
# __getattr__ and __setattr__ of Any (numpy views of the C struct); the counts the project reads
# are typed. Submodules that are Python (mujoco.rollout, mujoco.viewer, mujoco.rendering) are
# not stubbed: the checker reads their source. When the project uses a name that is not here,
# add it here with the signature from `help(mujoco.<name>)`.
import enum
from collections.abc import Mapping
from typing import Any, SupportsFloat, SupportsIndex, SupportsInt

import numpy as np
from mujoco.rendering.classic.renderer import Renderer as Renderer
from numpy.typing import NDArray

_Int = SupportsInt | SupportsIndex
_Vec = NDArray[np.float64]

class mjtObj(enum.IntEnum):
    mjOBJ_BODY = 1
    mjOBJ_JOINT = 3
    mjOBJ_GEOM = 5
    mjOBJ_SITE = 6
    mjOBJ_ACTUATOR = 19
    mjOBJ_KEY = 24

class mjtJoint(enum.IntEnum):
    mjJNT_FREE = 0
    mjJNT_BALL = 1
    mjJNT_SLIDE = 2
    mjJNT_HINGE = 3

class mjtGeom(enum.IntEnum):
    mjGEOM_PLANE = 0
    mjGEOM_SPHERE = 2
    mjGEOM_CAPSULE = 3
    mjGEOM_ELLIPSOID = 4
    mjGEOM_CYLINDER = 5
    mjGEOM_BOX = 6
    mjGEOM_MESH = 7
    mjGEOM_LINE = 103

class mjtTrn(enum.IntEnum):
    mjTRN_JOINT = 0

class mjtGain(enum.IntEnum):
    mjGAIN_FIXED = 0

class mjtBias(enum.IntEnum):
    mjBIAS_AFFINE = 1

class mjtDyn(enum.IntEnum):
    mjDYN_NONE = 0

class mjtSensor(enum.IntEnum):
    mjSENS_ACTUATORFRC = 15
    mjSENS_CONTACT = 42

class mjtState(enum.IntEnum):
    mjSTATE_CTRL = 64
    mjSTATE_FULLPHYSICS = 24607

class mjtTexture(enum.IntEnum):
    mjTEXTURE_SKYBOX = 2

class mjtBuiltin(enum.IntEnum):
    mjBUILTIN_GRADIENT = 1

class mjtCamera(enum.IntEnum):
    mjCAMERA_FREE = 0

class mjtCatBit(enum.IntEnum):
    mjCAT_DECOR = 4

class MjModel:
    nq: int
    nv: int
    nu: int
    na: int
    njnt: int
    nbody: int
    ngeom: int
    nsite: int
    nkey: int
    nsensor: int
    nsensordata: int
    @staticmethod
    def from_xml_path(filename: str, assets: Mapping[str, bytes] | None = None) -> MjModel: ...
    @staticmethod
    def from_xml_string(xml: str, assets: Mapping[str, bytes] | None = None) -> MjModel: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjData:
    time: float
    def __init__(self, model: MjModel, /) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjSpec:
    def __init__(self) -> None: ...
    @staticmethod
    def from_file(filename: str, include: Mapping[str, bytes] | None = None,
                  assets: dict[str, bytes] | None = None) -> MjSpec: ...
    @staticmethod
    def from_string(xml: str, include: Mapping[str, bytes] | None = None,
                    assets: dict[str, bytes] | None = None) -> MjSpec: ...
    def compile(self) -> MjModel: ...
    def to_xml(self) -> str: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjvGeom:
    def __init__(self) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjvCamera:
    def __init__(self) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjvOption:
    def __init__(self) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

class MjvScene:
    ngeom: int
    maxgeom: int
    geoms: Any
    def __init__(self, model: MjModel = ..., maxgeom: _Int = ...) -> None: ...
    def __getattr__(self, name: str) -> Any: ...
    def __setattr__(self, name: str, value: Any) -> None: ...

def mj_name2id(m: MjModel, type: _Int, name: str) -> int: ...
def mj_id2name(m: MjModel, type: _Int, id: _Int) -> str | None: ...
def mj_forward(m: MjModel, d: MjData) -> None: ...
def mj_kinematics(m: MjModel, d: MjData) -> None: ...
def mj_fwdPosition(m: MjModel, d: MjData) -> None: ...
def mj_step(m: MjModel, d: MjData, nstep: _Int = 1) -> None: ...
def mj_fullM(m: MjModel, d: MjData, dst: _Vec) -> None: ...
def mj_stateSize(m: MjModel, sig: _Int) -> int: ...
def mj_getState(m: MjModel, d: MjData, state: _Vec, sig: _Int) -> None: ...
def mj_setState(m: MjModel, d: MjData, state: _Vec, sig: _Int) -> None: ...
def mjv_initGeom(geom: MjvGeom, type: _Int, size: _Vec, pos: _Vec, mat: _Vec,
                 rgba: NDArray[np.float32]) -> None: ...
def mjv_connector(geom: MjvGeom, type: _Int, width: SupportsFloat | SupportsIndex,
                  from_: _Vec, to: _Vec) -> None: ...
def mju_quat2Mat(res: _Vec, quat: _Vec) -> None: ...
