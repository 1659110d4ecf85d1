"""Per-member outcomes of batched solves: ``errors="raise"`` or ``errors="nan"``.

A batched solver either raises for the whole call, naming the failing batch
indices (``errors="raise"``, the default), or returns NaN for the failing
members only (``errors="nan"``) together with a :class:`BatchOutcome` that
says which members failed and why, and issues one
:class:`BatchMemberWarning`.  A sweep over a grid with a few unstable points
still returns the rest.
"""

from __future__ import annotations

from contextlib import contextmanager

import warnings
from dataclasses import dataclass, field

import numpy as np

from ._checks import _indices

__all__ = ["BatchOutcome", "BatchMemberWarning", "ERRORS"]

ERRORS = ("raise", "nan")


class BatchMemberWarning(RuntimeWarning):
    """Some members of a batch failed and were returned as NaN (``errors="nan"``).

    The warning carries the :class:`BatchOutcome` as ``outcome``.
    """

    def __init__(self, message: str, outcome: "BatchOutcome") -> None:
        super().__init__(message)
        self.outcome = outcome


@dataclass(frozen=True)
class BatchOutcome:
    """Which members of a batch of shape ``failed.shape`` failed, and why.

    Attributes
    ----------
    failed : ndarray of bool, shape S
        True where the member failed (its results are NaN).
    reasons : dict
        Batch index (a tuple) -> one-line reason, for every failed member.
    """

    failed: np.ndarray
    reasons: dict = field(default_factory=dict)

    @property
    def indices(self) -> list:
        """Batch indices (tuples) of the failed members, in C order."""
        return [tuple(int(i) for i in row) for row in np.argwhere(self.failed)]

    @property
    def ok(self) -> bool:
        return not bool(np.any(self.failed))

    @classmethod
    def none(cls, shape: tuple) -> "BatchOutcome":
        """Nothing failed in a batch of ``shape``."""
        return cls(np.zeros(shape, dtype=bool), {})

    def merge(self, other: "BatchOutcome") -> "BatchOutcome":
        """Failures of either (same batch shape); the first reason given wins."""
        failed = np.asarray(self.failed) | np.asarray(other.failed)
        return BatchOutcome(failed, {**other.reasons, **self.reasons})


@contextmanager
def _quiet_members():
    """Hold back the members' :class:`BatchMemberWarning` inside: the caller warns once, for the whole batch.

    The inner solves run with ``errors="nan"``; their outcomes are merged and
    reported by one :func:`_warn` (or raised) by the caller, so a failed member
    is named once, where the user called, not by every solve beneath.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BatchMemberWarning)
        yield


def _check_errors(errors: object) -> str:
    """Return ``errors`` if it is one of :data:`ERRORS`, else raise naming it."""
    if not (isinstance(errors, str) and errors in ERRORS):
        raise ValueError(f'errors must be "raise" or "nan"; got {errors!r}')
    return errors


def _warn(where: str, outcome: BatchOutcome, stacklevel: int = 3) -> None:
    """One warning for the failed members of ``outcome`` (none if nothing failed)."""
    if outcome.ok:
        return
    idx = outcome.indices
    message = (f"{where}: {len(idx)} of {outcome.failed.size} members failed and are NaN "
               f"(batch indices {_indices(outcome.failed)}); first: {outcome.reasons.get(idx[0], 'failed')}")
    warnings.warn(BatchMemberWarning(message, outcome), stacklevel=stacklevel)


class _Verdicts:
    """Per-member failures collected while a batched solve runs.

    Each :meth:`add` records a mask, the exception type that ``errors="raise"``
    raises for it and a message template whose ``{at}`` becomes " at batch
    index i" (empty in the per-member reasons).  A member keeps its first
    reason.
    """

    def __init__(self, shape: tuple) -> None:
        self.shape = tuple(shape)
        self.failed = np.zeros(self.shape, dtype=bool)
        self.reasons: dict = {}
        self._groups: list = []

    def add(self, mask, error: type, template: str) -> None:
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), self.shape) & ~self.failed
        if not mask.any():
            return
        self.failed = self.failed | mask
        reason = template.format(at="")
        for row in np.argwhere(mask):
            self.reasons[tuple(int(i) for i in row)] = reason
        self._groups.append((error, template, mask))

    def outcome(self) -> BatchOutcome:
        return BatchOutcome(self.failed.copy(), dict(self.reasons))

    def raise_first(self) -> None:
        """Raise for the first kind of failure recorded (naming its indices), if any."""
        if not self._groups:
            return
        from ._checks import _at

        error, template, mask = self._groups[0]
        message = template.format(at=_at(mask))
        others = int(self.failed.sum() - mask.sum())
        if others:
            message += f" (and {others} other member{'s' if others > 1 else ''} failed for other reasons)"
        raise error(message)

    def finish(self, where: str, errors: str, stacklevel: int = 4) -> BatchOutcome:
        """Raise (``errors="raise"``) or warn once (``errors="nan"``); return the outcome."""
        if errors == "raise":
            self.raise_first()
        outcome = self.outcome()
        _warn(where, outcome, stacklevel=stacklevel)
        return outcome
