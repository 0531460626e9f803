"""Compare two generated task folders by meaning, not byte for byte.

The same parts (names, meshes, densities), poses within :data:`POSITION_TOL_M` and
:data:`ANGLE_TOL_RAD` (an angle of pi or -pi, or a gimbal-locked roll and yaw, is one rotation),
grasps as sets (matched by arm, pose and width, whatever names they were given), grasp pairs as
sets of matched grasps, the same obstacles, surfaces, connections and overlaps. Every world-
reproduction test uses :func:`world_differences` (or :func:`assert_same_world`), so a real change
still fails and float noise does not.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from pr2_assembly.model import load_task
from pr2_assembly.model.fastening import fastened_partners
from pr2_assembly.model.geometry import pose_from_xyzrpy, rotation_angle

POSITION_TOL_M = 1e-6
ANGLE_TOL_RAD = 1e-6
NUMBER_TOL = 1e-9  # widths, depths, heights: written rounded to 1e-9


def read_world(folder) -> dict:
    return yaml.safe_load((Path(folder) / "task.yaml").read_text())


def same_pose(a, b) -> bool:
    """Two ``[x, y, z, alpha, beta, gamma]`` within the tolerances (as rotations, not angles)."""
    pa, pb = pose_from_xyzrpy(a), pose_from_xyzrpy(b)
    close = np.linalg.norm(pa[:3, 3] - pb[:3, 3]) <= POSITION_TOL_M
    return bool(close and rotation_angle(pa[:3, :3], pb[:3, :3]) <= ANGLE_TOL_RAD)


def _close(a, b, tol: float = NUMBER_TOL) -> bool:
    return np.shape(a) == np.shape(b) and bool(np.allclose(a, b, rtol=0.0, atol=tol))


def _grasp_matching(new: list, old: list) -> dict | None:
    """new grasp name -> old grasp name, one to one, or None when the sets differ."""
    matched, free = {}, list(old)
    for grasp in new:
        same = [
            g
            for g in free
            if g["arm"] == grasp["arm"]
            and _close(g["width"], grasp["width"])
            and same_pose(g["pose"], grasp["pose"])
        ]
        if not same:
            return None
        matched[grasp["name"]] = same[0]["name"]
        free.remove(same[0])
    return matched if not free else None


def _part_differences(name: str, new: dict, old: dict) -> list[str]:
    plain = (set(new) | set(old)) - {"initial", "goal", "grasps", "grasp_pairs", "density"}
    problems = [
        f"part {name}: {k} {new.get(k)!r} != {old.get(k)!r}"
        for k in sorted(plain)
        if new.get(k) != old.get(k)
    ]
    if not _close(new.get("density", 0.0), old.get("density", 0.0)):
        problems.append(f"part {name}: density {new.get('density')} != {old.get('density')}")
    for key in ("initial", "goal"):
        if not same_pose(new[key], old[key]):
            problems.append(f"part {name}: {key} {new[key]} != {old[key]}")
    matching = _grasp_matching(new.get("grasps", []), old.get("grasps", []))
    if matching is None:
        return [*problems, f"part {name}: grasps differ as sets: {new.get('grasps')} != {old.get('grasps')}"]
    pairs_new = {tuple(matching.get(g) for g in pair) for pair in new.get("grasp_pairs", [])}
    if pairs_new != {tuple(pair) for pair in old.get("grasp_pairs", [])}:
        problems.append(
            f"part {name}: grasp_pairs differ: {new.get('grasp_pairs')} != {old.get('grasp_pairs')}"
        )
    return problems


def _by_name(entries) -> dict:
    return {e["name"]: e for e in entries or []}


def _posed_differences(kind: str, new: list, old: list) -> list[str]:
    new, old = _by_name(new), _by_name(old)
    if set(new) != set(old):
        return [f"{kind}: {sorted(new)} != {sorted(old)}"]
    problems = []
    for name in sorted(new):
        a, b = new[name], old[name]
        if {k: v for k, v in a.items() if k != "pose"} != {k: v for k, v in b.items() if k != "pose"}:
            problems.append(f"{kind} {name}: {a} != {b}")
        elif "pose" in a and not same_pose(a["pose"], b["pose"]):
            problems.append(f"{kind} {name}: pose {a['pose']} != {b['pose']}")
    return problems


def _overlaps(data: dict) -> dict:
    return {frozenset((a, b)): depth for a, b, depth in data.get("overlaps", [])}


def _setting_differences(new: dict, old: dict) -> list[str]:
    problems = []
    for key in ("contact_tolerance_m", "fasten"):
        if new.get(key) != old.get(key):
            problems.append(f"{key}: {new.get(key)!r} != {old.get(key)!r}")
    if sorted(map(str, new.get("connections", []))) != sorted(map(str, old.get("connections", []))):
        problems.append(f"connections: {new.get('connections')} != {old.get('connections')}")
    overlaps_new, overlaps_old = _overlaps(new), _overlaps(old)
    if set(overlaps_new) != set(overlaps_old) or not all(
        _close(overlaps_new[k], overlaps_old[k]) for k in overlaps_new
    ):
        problems.append(f"overlaps: {new.get('overlaps')} != {old.get('overlaps')}")
    robot_new, robot_old = new.get("robot") or {}, old.get("robot") or {}
    if set(robot_new) != set(robot_old) or not _close(
        robot_new.get("torso_height"), robot_old.get("torso_height")
    ):
        problems.append(f"robot: {robot_new} != {robot_old}")
    elif "base_pose" in robot_new and not same_pose(robot_new["base_pose"], robot_old["base_pose"]):
        problems.append(f"robot base_pose: {robot_new['base_pose']} != {robot_old['base_pose']}")
    lower, upper = (new.get("workspace") or {}).get("lower"), (new.get("workspace") or {}).get("upper")
    if not (_close(lower, old["workspace"]["lower"]) and _close(upper, old["workspace"]["upper"])):
        problems.append(f"workspace: {new.get('workspace')} != {old.get('workspace')}")
    surfaces_new, surfaces_old = _by_name(new.get("surfaces")), _by_name(old.get("surfaces"))
    if set(surfaces_new) != set(surfaces_old) or not all(
        all(_close(surfaces_new[n][k], surfaces_old[n][k]) for k in ("lower", "upper", "z"))
        for n in surfaces_new
    ):
        problems.append(f"surfaces: {new.get('surfaces')} != {old.get('surfaces')}")
    return problems


def world_differences(new: dict, old: dict, *, with_name: bool = False) -> list[str]:
    """What differs in meaning between two task.yaml mappings (empty when they are the same world).

    ``with_name``: also the task's name (a regenerated folder of another name is the same world).
    """
    renamed = with_name and new.get("name") != old.get("name")
    problems = [f"name: {new.get('name')!r} != {old.get('name')!r}"] if renamed else []
    known = {"name", "robot", "workspace", "contact_tolerance_m", "fasten", "connections", "overlaps",
             "surfaces", "obstacles", "parts"}  # fmt: skip
    extra = (set(new) | set(old)) - known
    problems += [
        f"{key}: {new.get(key)!r} != {old.get(key)!r}"
        for key in sorted(extra)
        if new.get(key) != old.get(key)
    ]
    problems += _setting_differences(new, old)
    problems += _posed_differences("obstacles", new.get("obstacles"), old.get("obstacles"))
    parts_new, parts_old = _by_name(new.get("parts")), _by_name(old.get("parts"))
    if list(parts_new) != list(parts_old):
        return [*problems, f"parts: {list(parts_new)} != {list(parts_old)}"]
    for name in parts_new:
        problems += _part_differences(name, parts_new[name], parts_old[name])
    return problems


def assert_same_world(new_folder, old_folder, *, with_name: bool = False) -> None:
    """The two folders hold the same world: task.yaml by meaning, and, loaded, the same parts
    fastened to the same partners (``fasten: contact`` finds them from the meshes)."""
    problems = world_differences(read_world(new_folder), read_world(old_folder), with_name=with_name)
    assert not problems, "\n".join(problems)
    partners = [fastened_partners(load_task(f)) for f in (new_folder, old_folder)]
    assert partners[0] == partners[1], partners
