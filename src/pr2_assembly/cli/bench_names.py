"""What names a ``bench`` sweep and its files, and what keys its partial log (issue 28).

A sweep of other arguments than its bench's defaults is told apart by a variant
(``furniture-bench --scale 4`` -> ``scale4``), in the names of its data, database, figures,
partial log (``bench/data/<bench>[-<worlds>][-<variant>].partial.jsonl``) and RESULTS.md
section; the default sweep keeps its names. The partial log is keyed by the same arguments:
those the bench reads, no other (:func:`keyed_arguments`).
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

# the arguments each bench reads besides --worlds (already in its names), and their short names
# in the names of its files (variant)
VARIANT_ARGUMENTS = {
    "all": (("seeds", "seeds"), ("compare_seeds", "compare")),
    "kit": (("seeds", "seeds"),),
    "object": (("seeds", "seeds"),),
    "recover": (("seeds", "seeds"),),
    "furniture-bench": (("seeds", "seeds"), ("scale", "scale")),
    "msl": (("msl_seeds", "seeds"), ("msl_budget", "budget")),
    "scale": (("sizes", "sizes"),),
    "ik": (("ik_samples", "samples"),),
}
# the least value of each count (--compare-seeds 0: no comparison runs), and the sizes' least
AT_LEAST = {"seeds": 1, "ik_samples": 1, "msl_seeds": 1, "compare_seeds": 0}
POSITIVE = ("scale", "msl_budget")  # finite and > 0: a size factor, a budget in seconds
LEAST_SIZE = 2


def default_seeds(which: str) -> int:
    """``--seeds`` when not given: a recover seed is 4 runs a world (one a fault kind)."""
    return 5 if which == "recover" else 20


def bad_argument(args) -> str:
    """The one-line error of the first argument out of its range ("" when all are in range),
    so that a bench given ``--scale 0`` or ``--seeds -1`` runs nothing and writes nothing."""
    for name in POSITIVE:
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            return f"--{name.replace('_', '-')}: expected a finite number above 0, got {value!r}"
    for name, least in AT_LEAST.items():
        if getattr(args, name) < least:
            return f"--{name.replace('_', '-')}: expected at least {least}, got {getattr(args, name)}"
    sizes = args.sizes.split(",")
    if not all(re.fullmatch(r"\s*\d+\s*", n) and int(n) >= LEAST_SIZE for n in sizes):
        return f"--sizes: expected integers of at least {LEAST_SIZE}, comma-separated, got {args.sizes!r}"
    return ""


def _text(value) -> str:
    """A value as it goes into a name, exactly: 4.0 -> ``4``, 2.0000001 -> ``2.0000001`` (a
    shortened float would give two sweeps of other values one name)."""
    return repr(value).removesuffix(".0") if isinstance(value, float) else str(value)


def variant(args, parser: argparse.ArgumentParser) -> str:
    """What tells this sweep from its bench's default one, for the names of its files
    (:meth:`.sweep.Options.named`), its partial log and its RESULTS.md section: ``<short
    name><value>`` of each argument the bench reads (:data:`VARIANT_ARGUMENTS`) that is not at
    its default (``parser``'s), joined by ``-`` (``furniture-bench --scale 4`` -> ``scale4``,
    ``all --seeds 2 --compare-seeds 0`` -> ``seeds2-compare0``); "" at the defaults, whose files
    keep their names."""
    parts = []
    for name, short in VARIANT_ARGUMENTS.get(args.which, ()):
        value = getattr(args, name)
        default = default_seeds(args.which) if name == "seeds" else parser.get_default(name)
        if value != default:  # sizes 2,4,8: sizes2_4_8
            parts.append(short + re.sub(r"[^A-Za-z0-9.]+", "_", _text(value)))
    return "-".join(parts)


def sorted_worlds(args) -> list[str]:
    """``--worlds`` as a sorted list: ``b,a`` and ``a,b`` are one sweep, of one name."""
    return sorted(args.worlds.split(",")) if args.worlds else []


def keyed_arguments(args) -> dict:
    """The arguments that key the sweep's partial log: the bench, its worlds and the arguments
    it reads (:data:`VARIANT_ARGUMENTS`); one it does not read (``all --scale 4``) computes the
    same runs, so it keys the same as its default."""
    keyed = {"which": args.which, "worlds": ",".join(sorted_worlds(args))}
    return keyed | {name: getattr(args, name) for name, _ in VARIANT_ARGUMENTS.get(args.which, ())}


def section(args) -> str:
    """The bench's name with its worlds (sorted) and its variant: its RESULTS.md section and
    its partial log."""
    name = "-".join([args.which, *sorted_worlds(args)])
    return f"{name}-{args.variant}" if args.variant else name


def partial_path(args, data_dir: Path) -> Path:
    """The sweep's partial log: ``<bench>[-<worlds>][-<variant>].partial.jsonl`` in
    ``data_dir``, or in ``--out``, so that two sweeps of one bench at once can each have
    their own."""
    return (Path(args.out) if args.out else Path(data_dir)) / f"{section(args)}.partial.jsonl"


def its_own(stem: str, args) -> bool:
    """A figure named for this bench (``furniture_bench``, ``all_success_and_stages``), its
    worlds (``recover-<worlds sorted>``) and its variant (``furniture_bench-scale4``): another
    bench running at the same time draws its own, and a sweep of other arguments than the
    defaults links only the figures of its own data (the others are the default sweeps')."""
    own = args.which.replace("-", "_")
    if args.worlds:
        own = "-".join([args.which, *sorted_worlds(args)])
    if args.variant:
        return stem == f"{own}-{args.variant}"
    return stem == own or (not args.worlds and stem.startswith(f"{own}_"))
