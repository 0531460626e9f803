"""Write what :func:`pr2_assembly.scenes.make_task` designed, and summarise it.

The folder is a plain task folder: ``task.yaml`` (the scene's robot and workspace, the obstacles
the parts do not stand on, ``contact_tolerance_m``, ``fasten: contact`` for the joints found in
the assembled model, ``overlaps`` with their measured depths, ``connections: screw`` for the
threads found) and ``meshes/`` (each part's mesh
as it came, moved into its part frame; the scene's obstacle meshes).
"""

from __future__ import annotations

import math
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import yaml

from pr2_assembly.authoring.squeeze_holds import squeeze_entries
from pr2_assembly.authoring.thread_fit import screw_connections
from pr2_assembly.model.geometry import xyzrpy_from_pose
from pr2_assembly.model.ordering import clean

MAX_GRASPS_WRITTEN = 4
MAX_PAIRS_WRITTEN = 3
OVERLAP_ROUND_M = 1e-4  # measured depths are written rounded up to this


def pose_list(pose: np.ndarray) -> list[float]:
    """``[x, y, z, alpha, beta, gamma]`` of a 4x4 pose (m, rad), rounded to 1e-9."""
    with warnings.catch_warnings():  # gimbal lock is exact here (a part on its side), not an error
        warnings.simplefilter("ignore", UserWarning)
        values = xyzrpy_from_pose(pose)
    angles = [math.pi if clean(a) == clean(-math.pi) else a for a in values[3:]]  # one sign for pi
    return [clean(v) for v in [*values[:3], *angles]]


def grasp_entries(holds) -> tuple[list[dict], list[list[str]]]:
    """task.yaml ``grasps`` and ``grasp_pairs`` of the holds (:class:`.grasp_holds.Hold`).

    One entry a grasp (``any`` when both arms use it); the first :data:`MAX_GRASPS_WRITTEN`
    grasps of single holds, or the grasps of the first :data:`MAX_PAIRS_WRITTEN` two-arm holds
    with their pairs as ``[right, left]`` names.
    """
    pairs = [h for h in holds if h.is_pair][:MAX_PAIRS_WRITTEN]
    uses = [(side, g) for h in pairs for side, g in h.grasps] if pairs else [h.grasps[0] for h in holds]
    arms: dict[int, set] = {}
    by_id = {}
    for side, grasp in uses:
        arms.setdefault(id(grasp), set()).add(side)
        by_id[id(grasp)] = grasp
    kept = list(by_id.items()) if pairs else list(by_id.items())[:MAX_GRASPS_WRITTEN]
    entries, names = [], {}
    for key, grasp in kept:
        arm = "any" if len(arms[key]) == 2 else next(iter(arms[key]))
        names[key] = f"g{len(entries)}"
        entries.append(
            {
                "name": names[key],
                "arm": arm,
                "pose": pose_list(grasp.tool_in_part),
                "width": clean(grasp.width),
            }
        )
    return entries, [[names[id(g)] for _, g in h.grasps] for h in pairs]


def overlap_entries(contacts, tolerance: float) -> list[list]:
    """``[a, b, depth]`` for every contact deeper than the tolerance, depth rounded up."""
    deep = [c for c in contacts if c.depth_m > tolerance]
    return [[*c.parts, math.ceil(c.depth_m / OVERLAP_ROUND_M) * OVERLAP_ROUND_M] for c in deep]


def task_data(design) -> dict:
    """The task.yaml mapping of a design."""
    robot = design.scene.robot
    lower, upper = design.scene.workspace
    parts = []
    for name in design.parts:
        goal = pose_list(design.goals[name])
        entry = {"name": name, "mesh": f"meshes/{name}.stl"}
        if name in design.densities:
            entry["density"] = design.densities[name]
        if name == design.base:
            entry.update({"initial": goal, "goal": goal, "grasps": []})
        else:
            holds = design.placed[name].holds
            grasps, pairs = grasp_entries([h for h in holds if not h.squeeze])
            entry.update({"initial": pose_list(design.placed[name].pose), "goal": goal, "grasps": grasps})
            if pairs:
                entry["grasp_pairs"] = pairs
            squeezes = squeeze_entries(design.parts[name], holds, design.goals[name])
            if squeezes:  # two closed grippers on opposite faces (docs/task_format.md)
                entry["squeezes"] = squeezes
            if name in (design.pushes or {}):
                entry["push"] = design.pushes[name].push.as_data()
        parts.append(entry)
    data = {
        "name": design.name,
        "robot": {"base_pose": pose_list(robot.base_pose), "torso_height": robot.torso_height},
        "workspace": {"lower": np.round(lower, 6).tolist(), "upper": np.round(upper, 6).tolist()},
        "contact_tolerance_m": design.tolerance_m,
        "fasten": "contact",
    }
    if design.scene.surfaces:  # a scene the base drives in: its stations face these tops
        data["surfaces"] = [
            {"name": s.name, "lower": list(s.lower), "upper": list(s.upper), "z": s.z}
            for s in design.scene.surfaces
        ]
    overlaps = overlap_entries(design.contacts, design.tolerance_m)
    if overlaps:
        data["overlaps"] = overlaps
    screws = screw_connections(design.contacts)
    if screws:
        data["connections"] = [c.as_data() for c in screws]
    data["obstacles"] = [
        {"name": o.name, "mesh": f"meshes/obstacle_{o.name}.stl", "pose": pose_list(o.pose)}
        for o in design.kept
    ]
    data["parts"] = parts
    return data


def write_task(design, folder: Path) -> Path:
    """(Re)write ``folder``: ``task.yaml`` and ``meshes/``."""
    meshes = folder / "meshes"
    if meshes.is_dir():
        shutil.rmtree(meshes)  # stale parts of an earlier run would linger otherwise
    meshes.mkdir(parents=True)
    for name, part in design.parts.items():
        part.mesh.export(meshes / f"{name}.stl")
    for obstacle in design.kept:
        obstacle.mesh.export(meshes / f"obstacle_{obstacle.name}.stl")
    text = yaml.safe_dump(task_data(design), sort_keys=False, width=120, default_flow_style=None)
    (folder / "task.yaml").write_text(f"# written by make_task; edit the assembled model instead\n{text}")
    return folder


def goal_depths(folder: Path, contacts) -> list:
    """``contacts`` with each meeting pair's overlap depth as the task loader measures it at the
    goals of the task written in ``folder``, where the loader would refuse it: deepened only
    where the measure (:func:`pr2_assembly.model.task_checks.goal_penetrations`, either way
    round) exceeds the listed depth plus the contact tolerance; every other contact as given.

    FCL's contact list between two detailed meshes is capped, so the deepest contact it returns
    depends on where the pair lies and what else is in the world: a life-size desk leg's
    shoulder in the desk top measured 1.44 mm in the assembled frame and 2.50 mm in the loader's
    goal world, which refused the 1.5 mm listed. Written with these depths, the task loads."""
    from pr2_assembly.model import task_yaml
    from pr2_assembly.model.task_checks import goal_penetrations

    task = task_yaml.load(folder)  # not validated: that is what is measured here
    measured = goal_penetrations(task)
    found = []
    for contact in contacts:
        depth = contact.depth_m
        if contact.gap_m == 0.0:
            a, b = contact.parts
            depth = max(depth, measured.get((a, b), 0.0), measured.get((b, a), 0.0))
        found.append(replace(contact, depth_m=float(depth)))
    return found


def summary(design) -> str:
    """One screen: parts, base, build orientation, who reaches what, connections and overlaps."""
    turned = design.orientation or ("upside down" if design.upside_down else "upright")
    lines = [
        f"task {design.name}: {len(design.parts)} parts on {design.surface.name} "
        f"(z {design.surface.z:.3f} m), base {design.base}, built {turned}"
    ]
    for name in design.parts:
        goal = design.goals[name][:3, 3].round(3).tolist()
        if name == design.base:
            lines.append(f"  {name:16s} stays at {goal}")
            continue
        placed = design.placed[name]
        arms = sorted({side for hold in placed.holds for side in hold.sides})
        start = placed.pose[:3, 3].round(3).tolist()
        first = placed.holds[0]
        kind = "squeezes" if first.squeeze else "two-arm pairs" if first.is_pair else "holds"
        held = f"{len(placed.holds)} {kind}"
        lines.append(
            f"  {name:16s} {start} -> {goal}  arms {'+'.join(arms)}, {held}, rest p={placed.probability:.2f}"
        )
        if name in (design.pushes or {}):
            choice = design.pushes[name]
            along = np.round(choice.push.direction, 3).tolist()
            lines.append(f"  {'':16s} let go {choice.push.distance_m * 100:.0f} cm short, pushed home along "
                         f"{along} by the {choice.side} gripper")  # fmt: skip
    joints = [c for c in design.contacts if c.depth_m <= design.tolerance_m]
    lines.append(f"  fasten: contact; {len(joints)} joints: " + ", ".join("-".join(c.parts) for c in joints))
    for a, b, depth in overlap_entries(design.contacts, design.tolerance_m):
        lines.append(f"  overlap {a}-{b}: {depth * 1000:.1f} mm (listed under overlaps)")
    for screw in screw_connections(design.contacts):
        pitch, radius = screw.thread.pitch_m * 1000, screw.thread.radius_m * 1000
        lines.append(f"  screw {'-'.join(screw.parts)}: pitch {pitch:.2f} mm, radius {radius:.1f} mm")
    return "\n".join(lines)


def swap_in(staging: Path, out: Path) -> None:
    """Replace only what the writer owns in ``out`` (its meshes and task.yaml) by ``staging``'s
    (a checked task: :func:`.task_making.write_checked`). The old meshes are set aside, not
    deleted, until the new task.yaml is in place, and put back if it cannot be: an error leaves
    the old task whole, never a task.yaml whose meshes are gone."""
    old = out / ".meshes.old"
    shutil.rmtree(old, ignore_errors=True)
    if (out / "meshes").exists():
        (out / "meshes").rename(old)
    try:
        (staging / "meshes").rename(out / "meshes")
        (staging / "task.yaml").replace(out / "task.yaml")  # atomic on one file system
    except BaseException:
        if (out / "meshes").exists() and old.exists():
            (out / "meshes").rename(staging / "meshes")
        if old.exists():
            old.rename(out / "meshes")
        raise
    shutil.rmtree(old, ignore_errors=True)
    staging.rmdir()
