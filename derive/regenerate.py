"""Regenerate, or check, a folder of generated modules.

:func:`regenerate` renders every layout and writes the files that changed.  It
never overwrites a file that is not an intact generated file (hand-edited, or
not generated at all) unless ``force`` is given, and never lets a user layout
replace a shipped model in the ``avabsorber.generated`` folder unless
``force`` is given.  :func:`check` renders into memory and reports a unified
diff against the folder.

Two files whose code is the same but whose header records other tool
versions (``# tools:``, see :mod:`avabsorber.vehicle.contract`) count as
unchanged: the versions are provenance, the code decides staleness.

Module names are compared case-insensitively as well: two layouts whose names
differ only in case (``Absorber`` and ``absorber``) would be one file on a
case-insensitive file system (macOS, Windows), so one run refuses them, and a
file is not written beside another that differs from it only in case.

Files are written atomically (a temporary file, named by a hash of the
file's name so that its length is bounded, then :func:`os.replace`) with
the mode an ordinary new file gets, ``0o666 & ~umask`` (``mkstemp`` alone
would leave them 0600, unreadable to other users of a shared install).
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from avabsorber.vehicle.contract import HEADER_LINES, parse_header
from avabsorber.vehicle.model import _lf_line_ends

from .codegen import load_layout_file, render_model, render_package_index
from .layout import LayoutError
from .layouts import CATALOGUE

__all__ = [
    "GENERATED_DIR",
    "Report",
    "RegenerationError",
    "render_catalogue",
    "render_layout_files",
    "regenerate",
    "check",
]

# The source folder of avabsorber.generated, wherever the package is installed.
GENERATED_DIR = Path(importlib.util.find_spec("avabsorber.generated").origin).parent


class RegenerationError(RuntimeError):
    """Refused to write: a target file is not an intact generated file."""


@dataclass
class Report:
    """What a regeneration or check found, file by file."""

    written: list = field(default_factory=list)
    unchanged: list = field(default_factory=list)
    stale: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    extra: list = field(default_factory=list)
    edited: list = field(default_factory=list)
    diff: str = ""

    @property
    def ok(self) -> bool:
        return not (self.stale or self.missing or self.extra or self.edited)


def render_catalogue() -> list:
    """Render every shipped layout and the package index."""
    files, names, sources = [], [], []
    layouts_dir = Path(importlib.util.find_spec(f"{__package__}.layouts").origin).parent
    # Shared parts (private modules) and the layouts a layout builds on are inputs too.
    shared = b"".join(p.read_bytes() for p in sorted(layouts_dir.glob("_*.py")))
    for name in CATALOGUE:
        module = importlib.import_module(f"{__package__}.layouts.{name}")
        source = Path(module.__file__).read_bytes() + b"\0" + shared + b"\0" + b"\0".join(
            (layouts_dir / f"{dep}.py").read_bytes() for dep in _catalogue_imports(module))
        layout = module.LAYOUT
        if layout.name != name:
            raise LayoutError(f"layouts/{name}.py: LAYOUT is named {layout.name!r}, expected {name!r}")
        files.append(render_model(layout, source, source=name))
        names.append(name)
        sources.append(source)
    files.append(render_package_index(names, sources))
    return files


def _catalogue_imports(module) -> list:
    """Names of catalogue layouts that ``module`` imports (its parts come from them)."""
    return sorted(n for n in CATALOGUE if n != module.__name__.rsplit(".", 1)[-1]
                  and getattr(module, n, None) is not None)


def render_layout_files(paths: list) -> list:
    """Render the user's layout files; every file is rendered before any is written.

    The files run in a child process (forked where the system can, so SymPy
    is not imported twice): a layout that ends its process (``os._exit``)
    cannot end ``derive`` with it, so that is reported as an error naming the
    file, never a success with nothing written.  A Ctrl-C (or a
    ``KeyboardInterrupt`` raised by a layout) is a :class:`KeyboardInterrupt`
    here.  Each layout runs with its own folder first on ``sys.path``, so it
    can import a helper module beside it; the helper's source is hashed
    with the layout's (``derive --check`` sees it change).
    """
    import multiprocessing
    import warnings

    paths = [Path(p) for p in paths]
    context = multiprocessing.get_context("fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn")
    receive, send = context.Pipe(duplex=False)
    child = context.Process(target=_render_child, args=(paths, send), daemon=True)
    with warnings.catch_warnings():  # Python >= 3.12 warns of fork with threads; the child only renders
        warnings.simplefilter("ignore", DeprecationWarning)
        child.start()
    send.close()
    loading = None
    try:
        while True:
            try:
                kind, value = receive.recv()
            except EOFError:  # the child ended without a verdict
                break
            if kind == "loading":
                loading = value
                continue
            child.join()
            if kind == "done":
                return value
            if kind == "interrupted":
                raise KeyboardInterrupt
            raise value
    finally:
        receive.close()
        if child.is_alive():
            child.kill()
        child.join()
    where = loading if loading is not None else ", ".join(map(str, paths))
    raise LayoutError(f"{where}: it ended the process (exit status {child.exitcode}) while being loaded, "
                      "so no module was rendered; a layout file must define LAYOUT and return")


def _render_child(paths: list, send) -> None:
    """The child of :func:`render_layout_files`: render ``paths`` and send the verdict through ``send``."""
    try:
        send.send(("done", _render_layouts(paths, lambda path: send.send(("loading", str(path))))))
    except KeyboardInterrupt:
        send.send(("interrupted", None))
    except LayoutError as exc:
        if isinstance(exc.__context__, KeyboardInterrupt):  # load_layout_file names the file; Ctrl-C is not bad input
            send.send(("interrupted", None))
        else:
            send.send(("error", LayoutError(str(exc))))
    except BaseException as exc:  # anything else the parent would have raised itself
        try:
            send.send(("error", exc))
        except Exception:  # not picklable: its type and message
            send.send(("error", RuntimeError(f"{type(exc).__name__}: {exc}")))
    finally:
        send.close()


def _render_layouts(paths: list, loading) -> list:
    files, seen = [], {}
    for path in paths:
        loading(path)
        layout, source = _load_beside(path)
        key = layout.name.casefold()
        if key in seen:
            other, where = seen[key]
            same = "" if other == layout.name else f" as {other!r} (names that differ only in case are one file on macOS and Windows)"
            raise LayoutError(f"{path}: layout name {layout.name!r} is also used by {where}{same}")
        seen[key] = (layout.name, path)
        try:
            files.append(render_model(layout, source, source=Path(path).name))
        except LayoutError as exc:
            raise LayoutError(f"{path}: {exc}") from None
    return files


def _load_beside(path: Path) -> tuple:
    """:func:`load_layout_file` with the layout's folder first on ``sys.path``; both restored after.

    Returns ``(LAYOUT, source)``, the source followed by that of every module
    the layout imported from its folder (a helper's change changes the hash).
    Those modules leave ``sys.modules`` again, so the next layout's helper of
    the same name is its own.
    """
    import sys

    folder = str(Path(path).resolve().parent)
    saved_path, before = list(sys.path), set(sys.modules)
    sys.path.insert(0, folder)
    try:
        layout, source = load_layout_file(path)
        helpers = sorted((name, module) for name, module in sys.modules.items() if name not in before)
        for name, module in helpers:
            file = getattr(module, "__file__", None)
            if file and Path(file).resolve().is_relative_to(folder):
                source += b"\0" + name.encode() + b"\0" + Path(file).read_bytes()
    finally:
        sys.path[:] = saved_path
        for name in set(sys.modules) - before:
            file = getattr(sys.modules[name], "__file__", None)
            if file and Path(file).resolve().is_relative_to(folder):
                del sys.modules[name]
    return layout, source


def _read(path: Path) -> str | None:
    """The text of ``path``; ``None`` if it is not UTF-8 text (so not ours)."""
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        return None


def _is_generated(path: Path) -> bool:
    text = _read(path) if path.suffix == ".py" and path.is_file() else None
    return text is not None and parse_header(_lf_line_ends(text)) is not None


def _code(text: str) -> str:
    """``text`` without its tools line (the third header line)."""
    lines = text.split("\n", HEADER_LINES)
    if parse_header(text) is None:
        return text
    return "\n".join(lines[:2] + lines[3:])


def check(files: list, out: Path, complete: bool) -> Report:
    """Compare the rendered ``files`` with ``out`` (nothing is written).

    ``complete`` says the files are the whole content of the folder, so other
    generated modules in it are reported as ``extra``.
    """
    out = Path(out)
    report = Report()
    diffs = []
    for f in files:
        target = out / f.name
        new = f.text  # exactly what regenerate writes (newline="\n", no translation)
        if not target.exists() and not target.is_symlink():
            report.missing.append(f.name)
            diffs += difflib.unified_diff([], new.splitlines(True), "/dev/null", str(target))
            continue
        old = _read(target) if target.is_file() else None
        if old is None:  # a folder, or not text: never ours
            report.edited.append(f.name)
            continue
        if _code(old) == _code(new):
            report.unchanged.append(f.name)
            continue
        header = parse_header(_lf_line_ends(old))  # a CRLF checkout is intact, and stale: rewritten with LF
        (report.stale if header and header.intact else report.edited).append(f.name)
        diffs += difflib.unified_diff(
            old.splitlines(True), new.splitlines(True), str(target), f"{target} (regenerated)"
        )
    if complete and out.is_dir():
        names = {f.name for f in files}
        for path in sorted(out.glob("*.py")):
            if path.name not in names and _is_generated(path):
                report.extra.append(path.name)
    report.diff = "".join(diffs)
    return report


def regenerate(files: list, out: Path, force: bool = False, complete: bool = False) -> Report:
    """Write ``files`` into ``out``, refusing to overwrite what is not ours.

    A target that exists and is not an intact generated file (edited by hand,
    or never generated) is only overwritten with ``force``.  With ``complete``,
    generated modules in ``out`` that are no longer produced are removed, again
    only with ``force``.  Nothing is written when anything is refused.
    """
    out = Path(out)
    _refuse_case_collisions(files, out)
    if not complete and not force:
        _refuse_shadowing(files, out)
    report = check(files, out, complete)
    if report.edited and not force:
        raise RegenerationError(
            f"refusing to overwrite {', '.join(report.edited)} in {out}: "
            "edited by hand or not generated by avabsorber.derive (use --force to overwrite)"
        )
    if report.extra and not force:
        raise RegenerationError(
            f"refusing to remove {', '.join(report.extra)} from {out}: generated from a layout that is "
            "no longer in the catalogue (remove it yourself or use --force)"
        )
    out.mkdir(parents=True, exist_ok=True)
    for f in files:
        if f.name in report.unchanged:
            continue
        _write_atomic(out / f.name, f.text)
        report.written.append(f.name)
    for name in report.extra:
        (out / name).unlink()
    return report


def _refuse_case_collisions(files: list, out: Path) -> None:
    """Refuse a file whose name differs only in case from another one, to write or in ``out``.

    On a case-insensitive file system the two are one file, so writing one
    would replace the other; ``--force`` does not lift this.
    """
    names = [f.name for f in files]
    existing = [p.name for p in out.glob("*.py")] if out.is_dir() else []
    by_key: dict = {}
    for name in names + existing:
        by_key.setdefault(name.casefold(), set()).add(name)
    clash = sorted(" and ".join(sorted(group)) for group in by_key.values()
                   if len(group) > 1 and group & set(names))
    if clash:
        raise RegenerationError(
            f"refusing to write into {out}: {'; '.join(clash)} differ only in case, so they would be "
            "one file on a case-insensitive file system (macOS, Windows); rename the layout"
        )


def _refuse_shadowing(files: list, out: Path) -> None:
    """A user layout written into the package folder must not replace a shipped model.

    Compared case-insensitively: ``Absorber.py`` is ``absorber.py`` on macOS.
    """
    if not out.exists() or out.resolve() != GENERATED_DIR.resolve():
        return
    shipped = {f"{name}.py".casefold() for name in CATALOGUE} | {"__init__.py"}
    clash = sorted(f.name for f in files if f.name.casefold() in shipped)
    if clash:
        raise RegenerationError(
            f"refusing to write {', '.join(clash)} into {out}: it would replace the shipped model "
            "of the same name (rename the layout, choose another --out, or use --force)"
        )


def _file_mode() -> int:
    """The mode the umask gives an ordinary new file (``0o666 & ~umask``)."""
    umask = os.umask(0o022)
    os.umask(umask)
    return 0o666 & ~umask


def _write_atomic(path: Path, text: str) -> None:
    # Named by a hash of the name, not the name: any name that fits the file system fits its temporary file.
    digest = hashlib.sha256(path.name.encode("utf-8", "surrogateescape")).hexdigest()[:16]
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".avabsorber-{digest}.", suffix=".tmp")
    try:
        os.chmod(tmp, _file_mode())
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
