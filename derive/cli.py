"""The ``avabsorber derive`` command (a plug-in of the ``avabsorber`` CLI).

Importing this module is cheap: SymPy is only imported when the command runs.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from avabsorber.folders import out_folder

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``derive`` sub-command to the ``avabsorber`` parser."""
    p = subparsers.add_parser(
        "derive",
        help="derive models from layouts and regenerate their numpy modules",
        description=(
            "Derive the equations of motion, state space, outputs and cost of each layout "
            "with SymPy and render its numpy module. Without LAYOUT files, regenerates "
            "the shipped catalogue into the avabsorber.generated package (or --out: a new or "
            "empty folder, or one that holds the catalogue already; never a folder of your own "
            "models, which a forgotten LAYOUT would otherwise overwrite)."
        ),
    )
    p.add_argument("layouts", nargs="*", metavar="LAYOUT", help="layout files (Python, defining LAYOUT)")
    p.add_argument("--out", type=out_folder,
                   help="output folder (required with LAYOUT files; without them: the package's generated "
                        "folder by default, or a new or empty folder, or one that holds the catalogue)")
    p.add_argument("--check", action="store_true",
                   help="render in memory and fail with a diff if the output folder is stale (writes nothing)")
    p.add_argument("--force", action="store_true",
                   help="overwrite files that were edited by hand or not generated")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``avabsorber derive``; return the exit status (0 ok, 1 stale or refused, 2 bad input).

    Errors from the file system (a read-only folder, ``--out`` naming a file,
    a folder where a module should be) and Ctrl-C end with one line on
    stderr and a non-zero status, never a traceback.
    """
    try:
        return _run(args)
    except KeyboardInterrupt:
        print("avabsorber derive: interrupted; nothing more was written", file=sys.stderr)
        return 130
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        print(f"avabsorber derive: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 1


def _run(args: argparse.Namespace) -> int:
    from .layout import LayoutError
    from .regenerate import GENERATED_DIR, RegenerationError, check, regenerate, render_catalogue, render_layout_files

    start = time.perf_counter()
    try:
        if args.layouts:
            if args.out is None:
                print("avabsorber derive: --out DIR is required with layout files", file=sys.stderr)
                return 2
            files, out, complete = render_layout_files(args.layouts), args.out, False
        else:
            refusal = _not_for_the_catalogue(args.out)
            if refusal:
                print(f"avabsorber derive: {refusal}", file=sys.stderr)
                return 2
            files, out, complete = render_catalogue(), args.out or GENERATED_DIR, True
    except LayoutError as exc:
        print(f"avabsorber derive: layout error: {exc}", file=sys.stderr)
        return 2
    if out.exists() and not out.is_dir():
        print(f"avabsorber derive: --out {out} is a file, not a folder", file=sys.stderr)
        return 2
    if args.check:
        report = check(files, out, complete)
        if not report.ok:
            sys.stdout.write(report.diff)
            for kind in ("stale", "edited", "missing", "extra"):
                for name in getattr(report, kind):
                    print(f"{kind}: {Path(out) / name}", file=sys.stderr)
            print(f"avabsorber derive --check: {out} is out of date; {_hint(args, report)}",
                  file=sys.stderr)
            return 1
        print(f"{len(files)} files in {out} are up to date ({time.perf_counter() - start:.2f} s)")
        return 0
    try:
        report = regenerate(files, out, force=args.force, complete=complete)
    except RegenerationError as exc:
        print(f"avabsorber derive: {exc}", file=sys.stderr)
        return 1
    for name in report.written:
        print(f"wrote {Path(out) / name}")
    for name in report.extra:
        print(f"removed {Path(out) / name} (no longer in the catalogue)")
    print(f"{len(report.written)} written, {len(report.unchanged)} unchanged "
          f"({time.perf_counter() - start:.2f} s)")
    return 0


def _not_for_the_catalogue(out: Path | None) -> str | None:
    """Why the shipped catalogue must not be regenerated into ``out`` (no LAYOUT files given), or None.

    The catalogue goes into the package's generated folder (no ``--out``), a
    folder that does not exist yet or is empty, or one that already holds it
    (its generated ``__init__.py``).  Any other folder is most likely the
    user's own models with the layout file forgotten: regenerating would add
    the catalogue there, and ``--force`` would remove their models.
    """
    from .regenerate import GENERATED_DIR, _is_generated

    if out is None or not out.is_dir() or out.resolve() == GENERATED_DIR.resolve():
        return None
    present = sorted(p.name for p in out.iterdir())
    if not present or _is_generated(out / "__init__.py"):
        return None
    shown = ", ".join(present[:5]) + (", ..." if len(present) > 5 else "")
    return (f"no LAYOUT files given, so this would regenerate the shipped catalogue into {out}, which holds "
            f"other files ({shown}), not the catalogue; did you forget the layout file? "
            f"`avabsorber derive LAYOUT.py --out {out}` (the catalogue goes into the package's generated "
            "folder without --out, or into a new or empty folder)")


def _hint(args: argparse.Namespace, report) -> str:
    """How to regenerate what ``args`` checked: ``run `avabsorber derive ...```.

    With ``--force`` when the check found files edited by hand (or not
    generated) or generated modules no longer produced, which the command
    without it would refuse; the hint names them.
    """
    words = ["avabsorber", "derive", *map(str, args.layouts)]
    if args.out is not None:
        words += ["--out", str(args.out)]
    lost = report.edited + report.extra
    if not lost:
        return f"run `{shlex.join(words)}`"
    return (f"run `{shlex.join(words + ['--force'])}` (it replaces or removes {', '.join(lost)}; "
            "keep a copy of any hand edits first)")
