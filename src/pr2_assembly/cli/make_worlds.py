"""``python -m pr2_assembly.cli.make_worlds worlds``: rewrite the scene folders and the furniture kit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pr2_assembly.scenes import write_kit, write_worlds


def parse_args(argv) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="make_worlds", description=__doc__)
    parser.add_argument("root", nargs="?", default="worlds", help="folder to write the worlds into")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    root = Path(parse_args(sys.argv[1:] if argv is None else argv).root)
    for folder in write_worlds(root):
        print(f"wrote {folder}")
    for folder in write_kit(root):  # after the worlds: the kit is laid out on worlds/table
        print(f"wrote {folder} (make_task)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
