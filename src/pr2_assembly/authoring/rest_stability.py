"""Does a part laid on a work surface stay there? Asked of the simulator, once a rest.

make_task's layout checks rests on the exact triangles; the simulator collides the fitted solid
pieces instead, and a rest on an edge and a knob that holds on the triangles can roll away
there. :func:`stays` drops the part alone at its spot in the surface's scene
(:func:`pr2_assembly.simulation.rest_drift`) and keeps the verdict on the
:class:`.task_layout.Surface` (one make_task call's).
"""

from __future__ import annotations

import logging

import numpy as np

from pr2_assembly.model import Part
from pr2_assembly.model.ordering import quantised

LOG = logging.getLogger(__name__)
STAY_M, STAY_RAD = 0.005, 0.05  # a part laid down that moves more in the simulator does not rest


def rest_key(part: Part, pose: np.ndarray) -> tuple:
    """A rest on one surface: the part's mesh content and its up direction in the part."""
    return (hash(part.mesh), len(part.mesh.faces), tuple(quantised(pose[2, :3], 1e-3)))


def stays(part: Part, pick: np.ndarray, surface) -> bool:
    """True if the part laid at ``pick`` stays there in the simulator of the surface's scene
    (:func:`pr2_assembly.simulation.rest_drift` within :data:`STAY_M`, :data:`STAY_RAD`;
    always, without a scene). Asked once a rest on this surface (``surface.rests``, one
    make_task call's, so runs in one process do not share verdicts): one it rolls out of is not
    tried again anywhere, one it stays in is not asked again (its first place, not near every
    edge)."""
    key = rest_key(part, pick)
    if surface.scene is None or key in surface.rests:
        return surface.scene is None or surface.rests[key]
    from pr2_assembly.simulation import rest_drift  # ODE: only make_task's layout needs it

    moved, turned = rest_drift(surface.scene, part, pick)
    surface.rests[key] = bool(moved <= STAY_M and turned <= STAY_RAD)
    if not surface.rests[key]:
        LOG.info(
            "%s: a rest moves %.0f mm / %.2f rad in the simulator; not used", part.name, moved * 1e3, turned
        )
    return surface.rests[key]
