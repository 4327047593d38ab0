"""The visual geoms of a MuJoCo model and their colours: the one rule every view follows.

A geom is visual when MuJoCo's viewer shows it by default: group 0, 1 or 2, and not fully
transparent. Its colour is its own ``rgba``, or its material's where the geom keeps MuJoCo's
default colour (how MuJoCo itself draws it). The studio's 3D view, the glTF export and any
other picture of an arm read them here.
"""

from __future__ import annotations

import mujoco
import numpy as np

__all__ = ["geom_rgba", "is_visual", "visual_geoms"]

#: MuJoCo's default geom colour: a geom with a material and this colour shows the material's.
_DEFAULT_RGBA = (0.5, 0.5, 0.5, 1.0)
#: Geom groups MuJoCo's viewer shows by default (0, 1, 2).
_VISIBLE_GROUPS = 3


def geom_rgba(model: mujoco.MjModel, g: int) -> tuple[float, float, float, float]:
    """Geom ``g``'s colour, red, green, blue, alpha in [0, 1]: its own, or its material's
    where it keeps MuJoCo's default."""
    rgba = model.geom_rgba[g]
    mat = int(model.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, _DEFAULT_RGBA):
        rgba = model.mat_rgba[mat]
    r, gr, b, a = (float(x) for x in rgba)
    return r, gr, b, a


def is_visual(model: mujoco.MjModel, g: int) -> bool:
    """Geom ``g`` is shown by MuJoCo's viewer by default: group 0-2, not fully transparent."""
    return int(model.geom_group[g]) < _VISIBLE_GROUPS and geom_rgba(model, g)[3] > 0


def visual_geoms(model: mujoco.MjModel, body: int | None = None) -> list[int]:
    """The visual geoms' ids, ascending: of ``body`` (its id) or, with None, of the model."""
    ids = range(model.ngeom) if body is None else np.flatnonzero(model.geom_bodyid == body)
    return [int(g) for g in ids if is_visual(model, int(g))]
