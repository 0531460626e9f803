"""What the placement search's two passes ask for twice with the same inputs, answered once.

:func:`.assembly_placement.place_assembly` searches the same grid of placements twice for a
model with a part wider than the jaws: with pinch holds alone, then with two-handed squeezes
after them. At one placement a part's goal, its obstruction (the surface, the parts placed
before it), its torsos and its pinch holds are the same in both passes: the squeeze pass checks
the pinch holds first again (each hold's verdict the same) and, where none works, asks for the
same push home (:func:`.push_release.find_push`, the pinch holds alone). Both are pure
functions of those inputs, so the second pass takes the first's answers: the same verdicts and
pushes, hence the same placements, errors and task, and no work counted twice (the cabinet's
push searches were most of its make_task).

A memo lives for one :func:`~.assembly_placement.place_assembly` call (a fresh one each
make_task), so what it counts depends on the inputs alone, not on what the process ran before
(:func:`pr2_assembly.model.work_clock.memo`'s rule for module caches). It is made only for a
model a squeeze pass may follow (nothing reads it otherwise), and frozen for that pass.
"""

from __future__ import annotations

import numpy as np


def placement_key(goals: dict) -> tuple:
    """The exact bits of every goal pose (name -> (4, 4)): one placement of the assembly (the
    same yaw and position give the same floats; any other gives other ones)."""
    return tuple((name, np.asarray(pose, dtype=float).tobytes()) for name, pose in goals.items())


def hold_key(hold) -> tuple:
    """A hold by its grasps' identities (the proposals are cached objects) and its kind."""
    return (bool(getattr(hold, "squeeze", False)), *((side, id(grasp)) for side, grasp in hold.grasps))


class PassMemo:
    """Verdicts of holds at a part's goal and pushes home, by placement (:func:`placement_key`)
    and part: shared by both passes of one :func:`~.assembly_placement.place_assembly`.
    ``frozen``: answers what it holds but keeps nothing new (the squeeze pass, the last to
    run: what it would keep is never read, and it is ~135 KB a placement)."""

    def __init__(self, frozen: bool = False):
        self.frozen = frozen
        self._verdicts: dict[tuple, dict] = {}  # (part, placement) -> {hold key: (grasps, verdict)}
        self._pushes: dict[tuple, tuple] = {}  # (part, placement, pinch keys) -> (grasps, PushChoice or None)

    def at(self, goals: dict) -> PlacementMemo:
        """This memo at one placement (``goals``: name -> (4, 4)), its key computed here once:
        a placement's every part and push asks by it (it was the bytes of every goal pose,
        built again for each part's verdicts and each push)."""
        return PlacementMemo(self, placement_key(goals))


class PlacementMemo:
    """A :class:`PassMemo` at one placement (``key``: :func:`placement_key`)."""

    def __init__(self, memo: PassMemo, key: tuple):
        self._memo, self._key = memo, key

    def verdicts(self, name: str) -> HoldVerdicts:
        """The verdicts known at ``name``'s goal of this placement (filled as they are found)."""
        return HoldVerdicts(self._memo, (name, self._key))

    def push(self, name: str, pinches, find):
        """``find()`` (a :class:`.push_release.PushChoice` or None) the first time ``name`` is
        pushed home at this placement with these ``pinches`` (the holds it searches); its
        answer after (kept with the pinches' grasps, so their ids are never reused)."""
        memo = self._memo
        key = (name, self._key, tuple(hold_key(h) for h in pinches))
        if key in memo._pushes:
            return memo._pushes[key][1]
        found = find()
        if not memo.frozen:
            memo._pushes[key] = (tuple(h.grasps for h in pinches), found)
        return found


class HoldVerdicts:
    """One part's hold verdicts at one goal (hold -> :class:`.reach_checks.Verdict`)."""

    def __init__(self, memo: PassMemo, key: tuple):
        self._memo, self._key = memo, key

    def get(self, hold):
        """The verdict found for ``hold`` (the same grasp objects), or None."""
        entry = self._memo._verdicts.get(self._key, {}).get(hold_key(hold))
        return None if entry is None else entry[1]

    def put(self, hold, verdict) -> None:
        """Keep ``hold``'s verdict (not in a frozen memo) with its grasps: they stay alive, so
        their ids are never reused. The goal's entry is made by its first verdict."""
        if not self._memo.frozen:
            found = self._memo._verdicts.setdefault(self._key, {})
            found[hold_key(hold)] = (hold.grasps, verdict)
