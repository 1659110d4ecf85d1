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
  (``total`` is None where it is not known in advance).

The bars are `tqdm <https://tqdm.github.io>`_'s; they only report, and no
result depends on them.
"""

from __future__ import annotations

import contextvars
import sys

import numpy as np

__all__: list = []

# Seconds of work before an automatic bar appears: quick calls stay silent.
_DELAY = 1.0
# A bar is drawing in this context: automatic bars of work nested inside it stay silent.
_SHOWING = contextvars.ContextVar("avabsorber_progress_showing", default=False)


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
    ``note(text)`` shows what is being done; a context manager that closes
    the bar (and lets nested automatic bars show again).
    """

    def __init__(self, total, desc: str, unit: str, bar=None, callback=None) -> None:
        self.total, self.desc, self.unit = total, desc, unit
        self.done = 0
        self._bar, self._callback = bar, callback
        self._token = _SHOWING.set(True) if bar is not None else None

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

    def write(self, text: str, file=None) -> None:
        """Print a line (to standard output by default) without tearing the bar."""
        if self._bar is not None:
            self._bar.write(text, file=file or sys.stdout)
        else:
            print(text, file=file or sys.stdout, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if self._token is not None:
            try:
                _SHOWING.reset(self._token)
            except ValueError:  # closed in another context than it was opened in
                _SHOWING.set(False)
            self._token = None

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
        show, delay = (not _SHOWING.get()) and _interactive(stream), _DELAY
    else:
        show, delay = bool(progress), 0.0
    if not show:
        return _Bar(total, desc, unit)
    from tqdm import tqdm

    return _Bar(total, desc, unit, bar=tqdm(total=total, desc=desc, unit=unit, file=stream, delay=delay,
                                            dynamic_ncols=True, leave=True))
