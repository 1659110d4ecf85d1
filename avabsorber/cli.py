"""The ``avabsorber`` command line.

Sub-commands of the runtime live here; ``derive`` belongs to the symbolic side
and is found as a plug-in through the ``avabsorber.commands`` entry point, so
the runtime never imports it (nor SymPy) unless that command is asked for.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from importlib.metadata import entry_points

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="avabsorber",
        description="Design and study vibration absorbers in vehicle suspensions.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    _add_reproduce(sub)
    seen = set()
    for ep in sorted(entry_points(group="avabsorber.commands"), key=lambda e: e.name):
        if ep.name not in seen:  # one install may be visible twice (e.g. editable + wheel)
            seen.add(ep.name)
            ep.load()(sub)
    return parser


def _add_reproduce(sub) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce Section 4 of Reina and Delle Rose (2016): figures and a claim-by-claim report",
        description="Run the paper's Section 4 with its stated parameters and write Figures 2-6, 8, 9, "
                    "report.md and report.json.",
    )
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default ./results)")
    p.add_argument("--force", action="store_true", help="overwrite results already in the folder")
    p.set_defaults(func=_run_reproduce)


def _run_reproduce(args: argparse.Namespace) -> int:
    from .figures import FIGURES, write_figures
    from .report import summary_table, write_report
    from .reproduce import reproduce

    start = time.perf_counter()
    out: Path = args.out
    ours = [*FIGURES, "report.md", "report.json"]
    existing = [name for name in ours if (out / name).exists()]
    if existing and not args.force:
        print(f"avabsorber reproduce: {out} already holds {', '.join(existing)}; "
              "use --force to overwrite or --out for another folder", file=sys.stderr)
        return 1
    out.mkdir(parents=True, exist_ok=True)

    def say(message: str) -> None:
        print(f"[{time.perf_counter() - start:5.1f} s] {message}", flush=True)

    result = reproduce(progress=say)
    say("writing figures")
    figures = write_figures(result, out)
    data = write_report(result, out, figures)
    print()
    print(summary_table(data))
    print()
    print(f"wrote {len(figures)} figures, report.md and report.json to {out} "
          f"in {time.perf_counter() - start:.1f} s")
    return 0


def main(argv: list | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
