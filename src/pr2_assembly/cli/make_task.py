"""``rosrun pr2_assembly make_task --assembled SRC --out DIR``: a task folder from an assembled model.

SRC is a folder of meshes in the assembled frame (one file a part) or a YAML of
``{name, mesh, pose}``; ``--furniture-bench MODEL [--scale S]`` reads one of FurnitureBench's
eight models instead (fetched by ``make setup``; see docs/furniture_bench.md).
Prints a one-screen summary; exits 1 with a one-line error naming the
file, field or part (a part that cannot be placed in reach) otherwise.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys

from pr2_assembly.authoring import (
    DEFAULT_SCENE,
    DEFAULT_TIME_LIMIT_S,
    FURNITURE_BENCH_MODELS,
    TURN_CHOICES,
    UPSIDE_DOWN_CHOICES,
    build_way,
    furniture_bench_source,
    make_task,
    make_task_summary,
)
from pr2_assembly.model.errors import AssemblyError


def parser() -> argparse.ArgumentParser:
    """The command's arguments."""
    p = argparse.ArgumentParser(prog="make_task", description=__doc__)
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--assembled", help="folder of meshes or YAML of {name, mesh, pose}")
    source.add_argument(
        "--furniture-bench", metavar="MODEL", choices=FURNITURE_BENCH_MODELS, help="a FurnitureBench model"
    )
    p.add_argument("--scale", type=float, default=1.0, help="size factor of a FurnitureBench model")
    p.add_argument("--out", required=True, help="task folder to write")
    p.add_argument("--scene", default=DEFAULT_SCENE, help=f"robot and work surface (default {DEFAULT_SCENE})")
    p.add_argument("--base", help="the part that stays put (default: most contacts, then largest)")
    p.add_argument("--upside-down", default="auto", choices=UPSIDE_DOWN_CHOICES)
    p.add_argument(
        "--turn",
        default="auto",
        choices=TURN_CHOICES,
        help="build orientation (default auto: the first that orders, upright or upside down, then sides)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the layout")
    p.add_argument("--contact-tolerance", type=float, help="m (default 0.001)")
    p.add_argument(
        "--time-limit",
        type=float,
        default=DEFAULT_TIME_LIMIT_S,
        help="work s (default 120): counted work, the same verdict on any machine; wall cap max(60, 30x)",
    )
    return p


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    if not args.time_limit > 0 or not math.isfinite(args.time_limit):  # nan fails the first test
        limit = f"--time-limit must be a positive, finite number of work seconds, not {args.time_limit:g}"
        print(f"error: make_task: {limit}", file=sys.stderr)
        return 1
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="make_task: %(message)s")
    try:
        build_way(args.upside_down, args.turn)  # a clash is reported before the model is read
        source = args.assembled
        if args.furniture_bench:
            source = furniture_bench_source(args.furniture_bench, args.scale)
        _task, design = make_task(
            source,
            args.out,
            scene=args.scene,
            base=args.base,
            upside_down=args.upside_down,
            seed=args.seed,
            tolerance=args.contact_tolerance,
            time_limit_s=args.time_limit,
            turn=args.turn,
        )
    except AssemblyError as exc:
        print(f"error: make_task: {exc}", file=sys.stderr)
        return 1
    print(make_task_summary(design))
    print(f"wrote {args.out}")
    return 0
