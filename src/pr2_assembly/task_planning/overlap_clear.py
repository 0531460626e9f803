"""A listed overlap is the parts' pose, not room to pass through each other (metres).

make_task lists a pair that crosses deeper than the contact tolerance at its goal under
``overlaps`` with the depth it measured (a print's or an export's error: the cabinet's left door
sits 4.75 mm into its body's end wall). A removal sweep allows that depth while the part is
still in the crossing it starts in: sliding along the wall keeps it. Once the sweep has taken
the part clear of it (the exact depth within the tolerance at some step), a new contact with
the same body is judged as any other, by the tolerance: a door lifted off its goal first leaves
the wall and then drives its clip 1.25 mm into its hinge rod, which blocks the right door (not
listed) and must block the left one too.
"""

from __future__ import annotations

CLEAR_STEP_M = 0.002
"""Steps (from the goal) at which a sweep is looked at for having left its listed crossing; a
crossing left between two steps and entered again is missed, which keeps the listed depth (the
rule before)."""


def cleared_before(clear, travel: float, step: float = CLEAR_STEP_M) -> bool:
    """Did the sweep leave its listed crossing before ``travel`` (m)? ``clear(t)`` says whether
    the part, moved ``t`` along the sweep, is within the tolerance of the body; tried at every
    ``step`` from the goal outward, the first clear one ends the search."""
    count = round(travel / step + 1e-9)
    return any(clear(round(k * step, 3)) for k in range(1, count))
