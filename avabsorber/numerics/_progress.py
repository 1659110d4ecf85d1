"""Progress bars for long work: one implementation for every caller (sweeps, optimisations, simulations).

Every long-running function takes ``progress=``:

- ``None`` (the default): a bar on standard error when it is interactive (a
  terminal, or a Jupyter kernel), shown only once the work has run for
  :data:`_DELAY` seconds, so that quick calls print nothing; nothing at all
  when standard error is not interactive (a pipe, a file, a CI log), and
  nothing for work nested inside another bar (its outer bar reports it);
- ``True``: a bar at once, on standard error, wherever it goes;
- ``False``: nothing;
- a callable ``progress(done, total)``: called instead of drawing a bar
  (``total`` is None where it is not known in advance); for work told in
  steps (:func:`_steps`, the reproduction), ``progress(message)``.

The bars are `tqdm <https://tqdm.github.io>`_'s; they only report, and no
result depends on them.
"""

from __future__ import annotations

import contextlib
import contextvars
import sys
import weakref

import numpy as np

__all__: list = []

# Seconds of work before an automatic bar appears: quick calls stay silent.
_DELAY = 1.0
# The bars drawing now: while one is, automatic bars (of work nested inside it) stay silent.  Weak, so
# that a bar left open by an error stops counting once it is gone.
_DRAWING: weakref.WeakSet = weakref.WeakSet()
# What progress=None means in this context: None (whether standard error is interactive), True (show
# whatever it is), False (nothing); set by the command line's --progress / --no-progress.
_DEFAULT = contextvars.ContextVar("avabsorber_progress_default", default=None)


@contextlib.contextmanager
def _default_progress(progress):
    """Within the block, ``progress=None`` is ``progress`` (None, True or False): the command line's
    --progress / --no-progress for the work a command runs; nested work still draws no bar of its own."""
    if progress is not None and not isinstance(progress, (bool, np.bool_)):
        raise TypeError(f"progress must be True, False or None; got {type(progress).__name__} {progress!r:.40}")
    token = _DEFAULT.set(None if progress is None else bool(progress))
    try:
        yield
    finally:
        _DEFAULT.reset(token)


def _check_progress(progress) -> None:
    """Refuse a ``progress=`` that is none of None, True, False or a callable, by name."""
    if not (progress is None or isinstance(progress, (bool, np.bool_)) or callable(progress)):
        raise TypeError(f"progress must be True, False, None or a callable(done, total); "
                        f"got {type(progress).__name__} {progress!r:.40}")


def _interactive(stream) -> bool:
    """True for a terminal, or for the standard error of a Jupyter kernel (its output is shown live)."""
    try:
        if stream.isatty():
            return True
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False
    shell = sys.modules.get("IPython")
    if shell is None or "ipykernel" not in sys.modules:
        return False
    try:
        ip = shell.get_ipython()
    except Exception:
        return False
    return ip is not None and type(ip).__name__ == "ZMQInteractiveShell" and stream is sys.stderr


class _Bar:
    """A running count of work done towards ``total`` (None: unknown), shown or not.

    ``advance(n)`` adds work done, ``to(done)`` sets it (never backwards),
    ``note(text)`` shows what is being done, ``step(message)`` does both for
    work counted in steps; a context manager that closes the bar (and lets
    automatic bars show again).
    """

    def __init__(self, total, desc: str, unit: str, bar=None, callback=None, on_step=None) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.done = 0
        self._bar, self._callback, self._on_step = bar, callback, on_step
        if bar is not None:
            _DRAWING.add(self)

    @property
    def shown(self) -> bool:
        return self._bar is not None or self._callback is not None

    def advance(self, n=1) -> None:
        self.to(self.done + n)

    def to(self, done) -> None:
        if done <= self.done:
            return
        step, self.done = done - self.done, done
        if self._bar is not None:
            self._bar.update(step)
        elif self._callback is not None:
            self._callback(done, self.total)

    def note(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def step(self, message: str) -> None:
        """One more step, about to do ``message``."""
        self.note(message)
        self.advance()
        if self._on_step is not None:
            self._on_step(message)

    def write(self, text: str, file=None) -> None:
        """Print a line (to standard output by default) without tearing the bar."""
        if self._bar is not None:
            self._bar.write(text, file=file or sys.stdout)
        else:
            print(text, file=file or sys.stdout, flush=True)

    def close(self) -> None:
        if getattr(self, "_bar", None) is not None:
            self._bar.close()
            self._bar = None
        _DRAWING.discard(self)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # at interpreter exit the modules it needs may be gone
            pass

    def __enter__(self) -> "_Bar":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _progress(progress, total, desc: str, unit: str = "it", *, stream=None) -> _Bar:
    """The bar of one piece of work: ``progress`` as described in the module docstring.

    ``total`` is the work to do (a count, or None if unknown); ``stream`` is
    where the bar is drawn (standard error at call time by default).
    """
    _check_progress(progress)
    if callable(progress) and not isinstance(progress, (bool, np.bool_)):
        return _Bar(total, desc, unit, callback=progress)
    stream = sys.stderr if stream is None else stream
    if progress is None:
        default = _DEFAULT.get()
        show = default is not False and not _DRAWING and (default is True or _interactive(stream))
        delay = 0.0 if default is True else _DELAY
    else:
        show, delay = bool(progress), 0.0
    if not show:
        return _Bar(total, desc, unit)
    from tqdm import tqdm

    return _Bar(total, desc, unit, bar=tqdm(total=total, desc=desc, unit=unit, file=stream, delay=delay,
                                            dynamic_ncols=True, leave=True))


def _steps(progress, desc: str) -> _Bar:
    """A bar of steps, each told by a message (:meth:`_Bar.step`): ``progress`` None, True or False as
    :func:`_progress`, or a callable ``progress(message)`` called with each message instead."""
    if callable(progress) and not isinstance(progress, (bool, np.bool_)):
        return _Bar(None, desc, "step", on_step=progress)
    if not (progress is None or isinstance(progress, (bool, np.bool_))):  # its callable takes a message
        raise TypeError(f"progress must be True, False, None or a callable(message); got {progress!r}")
    return _progress(progress, None, desc, "step")
