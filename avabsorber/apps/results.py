"""A results folder written all at once: checked before computing, filled in a staging folder.

:func:`results_folder` is a context manager for the commands that write files
into an ``--out`` folder.  On entry, before any computation, it refuses a
folder it could not fill (a file in its place, a path below a file, no write
permission, a result name taken by a folder, results already there without
``force``) and creates a hidden staging folder.  The body writes into the
staging folder; on success the files move into place (``os.replace``, atomic
for each file) and the staging folder goes.  On any error or Ctrl-C the
staging folder is removed, so an interrupted run leaves nothing that blocks
the next one.

Two runs writing into one folder at once would replace each other's results
file by file, so a run holds a lock on ``out/.avabsorber.lock`` (an
operating-system lock, released when the process ends, however it ends) from
its check to its last rename; a second run is refused at once with
:class:`ResultsBusyError`, naming the process holding it.  The results are
checked again once the lock is held, so a run that waited for nothing
cannot overwrite what another run has just written.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import secrets
from pathlib import Path
from typing import Iterator, Sequence

__all__ = ["LOCK_NAME", "ResultsBusyError", "ResultsExistError", "check_writable", "results_folder"]

_STAGING_PREFIX = ".avabsorber-staging-"
LOCK_NAME = ".avabsorber.lock"


class ResultsExistError(FileExistsError):
    """The folder already holds results and overwriting was not asked for."""


class ResultsBusyError(FileExistsError):
    """Another run is writing into the folder (it holds the folder's lock)."""


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def check_writable(out: Path, names: Sequence[str], force: bool) -> None:
    """Raise (an :class:`OSError` subclass, with a one-line message) unless ``out`` can receive ``names``.

    Checked: ``out`` is not a broken symbolic link; ``out`` and its nearest
    existing ancestor are folders and writable;
    no name in ``out`` is a folder; without ``force``, no name exists yet.
    """
    out = Path(out)
    if out.is_symlink() and not out.exists():  # the final rename would fail after the computation
        raise FileNotFoundError(f"--out {out} is a symbolic link to {os.readlink(out)}, which does not exist; "
                                "create that folder or give another --out")
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file, not a folder; give a folder for the results")
    base = _nearest_existing(out)
    if not base.is_dir():
        raise NotADirectoryError(f"--out {out} lies below {base}, which is a file, not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise PermissionError(f"--out {out}: no permission to write into {base}")
    folders = [name for name in names if (out / name).is_dir()]
    if folders:
        raise IsADirectoryError(f"--out {out} holds folders named like the results ({', '.join(folders)}); "
                                "move them or choose another --out")
    existing = [name for name in names if (out / name).exists()]
    if existing and not force:
        raise ResultsExistError(f"{out} already holds {', '.join(existing)}; "
                                "use --force to overwrite or --out for another folder")


@contextlib.contextmanager
def results_folder(out: Path, names: Sequence[str], force: bool = False) -> Iterator[Path]:
    """Check ``out`` (see :func:`check_writable`), then yield a staging folder to write ``names`` into.

    On a normal exit every file written into the staging folder replaces its
    namesake in ``out`` (which is created if needed); on an exception,
    KeyboardInterrupt included, ``out`` is left as it was (a folder this run
    created is removed again).  While the body runs, ``out`` is locked: a
    second run into it raises :class:`ResultsBusyError`.
    """
    out = Path(out)
    check_writable(out, names, force)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    try:
        with _locked(out):
            check_writable(out, names, force)  # another run may have finished into it meanwhile
            # os.mkdir honours the umask (mkdtemp would make the results private).
            staging = out / f"{_STAGING_PREFIX}{os.getpid()}-{secrets.token_hex(4)}"
            staging.mkdir()
            try:
                yield staging
                _commit(staging, out)
            except BaseException:
                shutil.rmtree(staging, ignore_errors=True)
                raise
    except BaseException:
        if created:
            with contextlib.suppress(OSError):
                out.rmdir()  # only if empty: nothing of anyone else's goes
        raise


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold the lock of ``out`` (``out/.avabsorber.lock``) or raise :class:`ResultsBusyError` at once.

    The lock is the system's (``flock``; ``msvcrt.locking`` on Windows), so a
    run killed without cleaning up holds nothing.  The file is removed on
    release; a run that locked a file just removed (its path now names another
    file, or none) tries again.
    """
    path = out / LOCK_NAME
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            if not _try_lock(fd):
                try:
                    owner = os.read(fd, 32).decode("ascii", "replace").strip() or "unknown"
                except OSError:  # Windows: the locked byte cannot be read
                    owner = "unknown"
                raise ResultsBusyError(
                    f"--out {out} is being written by another avabsorber run (process {owner}, which holds "
                    f"{path}); wait for it to finish or give another --out")
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
            if same:
                break
        except BaseException:
            os.close(fd)
            raise
        os.close(fd)  # the file was removed by the run that released it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)  # before unlocking, so a waiting run never locks a file that is going
        os.close(fd)


def _try_lock(fd: int) -> bool:
    """Lock ``fd`` without waiting; False if another process holds it."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def _commit(staging: Path, out: Path) -> None:
    for path in sorted(staging.iterdir()):
        os.replace(path, out / path.name)
    staging.rmdir()
