"""Where the simulated finger pads meet a part: rays from the pad faces, against the part's ODE
geoms (:func:`probe`) or its exact triangles (:func:`exact_patch`), give the closing gap and the
contact patch that :mod:`.sim_grasp` takes its friction capacity from. Tool frame; units m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ode

from pr2_assembly.model.geometry import invert
from pr2_assembly.robot.gripper import ray_hits
from pr2_assembly.simulation.sim_robot import SimArm

RAY_MARGIN_M = 0.004  # rays start this far outside the pad faces
PROBE_SAMPLES = (7, 3)  # rays along tool x and tool z over one pad


@dataclass(frozen=True)
class Pads:
    """Finger pad geometry in the tool frame (m): pad extents along x and z, inner faces along y."""

    x0: float
    x1: float
    z0: float
    z1: float
    y_left: float
    y_right: float


@dataclass(frozen=True)
class Patch:
    """Contact patch on a part, tool frame: centre (3,) m, extents ``lx``, ``lz`` m, closed gap m."""

    centre: np.ndarray
    lx: float
    lz: float
    closed_gap: float


def pads(arm: SimArm, gap: float) -> Pads:
    """Pad faces of the finger tips at opening ``gap`` (m), from the URDF tip collision boxes."""
    inv_tool = invert(arm.member_in_gripper(arm.tool_link, gap))
    faces = {}
    for geom in arm.gripper.geoms:
        if not geom.link.endswith("finger_tip_link") or not isinstance(geom, ode.GeomBox):
            continue
        box = inv_tool @ arm.member_in_gripper(geom.link, gap) @ geom.origin
        half = np.abs(box[:3, :3]) @ (np.asarray(geom.getLengths()) / 2.0)
        lo, hi = box[:3, 3] - half, box[:3, 3] + half
        faces[geom.link.split("_gripper_")[1][0]] = (lo, hi)
    (lo_l, hi_l), (lo_r, hi_r) = faces["l"], faces["r"]
    return Pads(
        max(lo_l[0], lo_r[0]),
        min(hi_l[0], hi_r[0]),
        max(lo_l[2], lo_r[2]),
        min(hi_l[2], hi_r[2]),
        float(lo_l[1]),
        float(hi_r[1]),
    )


def _first_hit(ray, geoms) -> float | None:
    depths = [c.getContactGeomParams()[2] for g in geoms for c in ode.collide(ray, g)]
    return min(depths) if depths else None


def _cast(tool: np.ndarray, start, direction, length: float, geoms) -> float | None:
    ray = ode.GeomRay(None, length)
    ray.set(tuple(tool[:3, :3] @ start + tool[:3, 3]), tuple(tool[:3, :3] @ direction))
    return _first_hit(ray, geoms)


def probe(arm: SimArm, part_geoms: dict, gap: float) -> tuple[str, Patch] | None:
    """The part between the pads of ``arm`` at opening ``gap`` and its contact patch, if any.

    Parameters
    ----------
    part_geoms : dict of str -> list of ode geoms
        Candidate parts.
    gap : float
        Current finger opening (m).
    """
    tool = arm.tool_pose()
    pad = pads(arm, gap)
    length = pad.y_left - pad.y_right + 2.0 * RAY_MARGIN_M
    xs = np.linspace(pad.x0, pad.x1, PROBE_SAMPLES[0])
    zs = np.linspace(pad.z0, pad.z1, PROBE_SAMPLES[1])
    best = None
    for name, geoms in part_geoms.items():
        hits = []
        for x in xs:
            for z in zs:
                top = _cast(tool, (x, pad.y_left + RAY_MARGIN_M, z), (0, -1, 0), length, geoms)
                bottom = _cast(tool, (x, pad.y_right - RAY_MARGIN_M, z), (0, 1, 0), length, geoms)
                if top is not None and bottom is not None:
                    hits.append((x, z, pad.y_left + RAY_MARGIN_M - top, pad.y_right - RAY_MARGIN_M + bottom))
        if hits and (best is None or len(hits) > len(best[1])):
            best = (name, hits)
    return None if best is None else (best[0], _patch(best[1], pad, xs, zs))


def exact_patch(arm: SimArm, triangles: np.ndarray, gap: float) -> Patch | None:
    """:func:`probe`'s patch measured on a part's exact triangles (``triangles`` (N, 3, 3), world
    frame) instead of its ODE geoms, or None when no pad ray pair meets them.

    A fitted piece stands outside a curved surface (the lamp hood's slabs, up to 1 cm a side), so
    fingers stopped on the geoms end wider than the grasp the planner measured on the triangles,
    and a release to that width plus the clearance was taken for a squeeze: the hand never let
    go. The fingers stop where the planner's grasp does."""
    tool = arm.tool_pose()
    pad = pads(arm, gap)
    length = pad.y_left - pad.y_right + 2.0 * RAY_MARGIN_M
    local = (triangles - tool[:3, 3]) @ tool[:3, :3]  # tool frame
    xs = np.linspace(pad.x0, pad.x1, PROBE_SAMPLES[0])
    zs = np.linspace(pad.z0, pad.z1, PROBE_SAMPLES[1])
    hits = []
    for x in xs:
        for z in zs:
            top = _first_triangle(local, (x, pad.y_left + RAY_MARGIN_M, z), -1.0, length)
            bottom = _first_triangle(local, (x, pad.y_right - RAY_MARGIN_M, z), 1.0, length)
            if top is not None and bottom is not None:
                hits.append((x, z, pad.y_left + RAY_MARGIN_M - top, pad.y_right - RAY_MARGIN_M + bottom))
    return _patch(hits, pad, xs, zs) if hits else None


def _first_triangle(triangles: np.ndarray, start, sign: float, length: float) -> float | None:
    """Distance along tool ``sign`` * y from ``start`` to the first of ``triangles``, within ``length``."""
    distances, _index = ray_hits(triangles, np.asarray(start, float), np.array([0.0, sign, 0.0]))
    distances = distances[distances <= length]
    return float(distances.min()) if len(distances) else None


def _patch(hits, pad: Pads, xs, zs) -> Patch:
    h = np.asarray(hits)
    dx = (xs[1] - xs[0]) / 2.0 if len(xs) > 1 else 0.0
    dz = (zs[1] - zs[0]) / 2.0 if len(zs) > 1 else 0.0
    x0, x1 = max(pad.x0, h[:, 0].min() - dx), min(pad.x1, h[:, 0].max() + dx)
    z0, z1 = max(pad.z0, h[:, 1].min() - dz), min(pad.z1, h[:, 1].max() + dz)
    top, bottom = float(h[:, 2].max()), float(h[:, 3].min())
    centre = np.array([(x0 + x1) / 2.0, (top + bottom) / 2.0, (z0 + z1) / 2.0])
    closed = 2.0 * max(top, -bottom)  # symmetric fingers stop at the outermost surface
    return Patch(centre, float(x1 - x0), float(z1 - z0), closed)
