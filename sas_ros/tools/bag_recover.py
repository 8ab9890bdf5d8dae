"""``bag_recover``: rebuild a valid bag from a recording that was not closed (killed, disk full, cut copy).

Reads every storage file of the bag (MCAP up to its last complete chunk, sqlite3 up to its last
commit), never modifies it, and writes the complete messages into a new bag with a metadata.yaml.

Example::

    bag_recover runs/20261212-221500/bag                 # writes runs/20261212-221500/bag_recovered
    bag_recover runs/20261212-221500/bag -o /tmp/fixed
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sas_ros.data.recover import recover_bag
from sas_ros.errors import SasError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bag_recover", description=__doc__.splitlines()[0])
    parser.add_argument("path", type=Path, help="bag directory (or a single .mcap/.db3 file) to recover")
    parser.add_argument("-o", "--output", type=Path, default=None, help="bag directory to create; default <path>_recovered")
    return parser


def main(args: list[str] | None = None) -> int:
    ns = build_parser().parse_args(args)
    try:
        summary = recover_bag(ns.path, ns.output)
    except (SasError, OSError) as err:
        print(f"bag_recover: error: {err}", file=sys.stderr)  # noqa: T201
        return 1
    print(summary.format())  # noqa: T201
    return 0


if __name__ == "__main__":
    sys.exit(main())
