"""The ``avabsorber`` command line.

Sub-commands of the runtime live here; ``derive`` belongs to the symbolic side
and is found as a plug-in through the ``avabsorber.commands`` entry point, so
the runtime never imports it (nor SymPy) unless that command is asked for.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="avabsorber",
        description="Design and study vibration absorbers in vehicle suspensions.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    seen = set()
    for ep in sorted(entry_points(group="avabsorber.commands"), key=lambda e: e.name):
        if ep.name not in seen:  # one install may be visible twice (e.g. editable + wheel)
            seen.add(ep.name)
            ep.load()(sub)
    return parser


def main(argv: list | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
