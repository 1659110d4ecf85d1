"""Models and closed loops as python-control and SciPy state-space systems.

- an open-loop model at given parameters, ``to_control(model, **params)``:
  x' = A x + [B1 B2] [d; u], y = C x + [0 D] [d; u] (eqs. 5-8), inputs the
  road velocities then the controls, outputs the model's outputs;
- any :class:`~avabsorber.vehicle.closed_loop.ClosedLoop` (every design,
  weighted loops of :func:`~avabsorber.vehicle.iso2631.weight_output` too):
  z' = A z + [B1 B_noise] [d; v], y = C z, with its named states, inputs its
  road columns then its sensor noises, outputs its named outputs.  A delayed
  road column is its track late by ``loop.tracks.delay`` [s], which a
  state-space model cannot hold: the export is exact per column, and
  ``tracks`` ties the columns (a Pade model of the delay is the user's
  choice, :func:`~avabsorber.vehicle.delay.pade_augment`).

:func:`to_control` returns ``control.StateSpace`` with ``states=``,
``inputs=`` and ``outputs=`` names (python-control is optional: it is
imported only here, with a clear error if missing); :func:`to_scipy` returns
``scipy.signal.StateSpace`` (which has no names; :func:`signal_names` gives them).

Batches: a system converts one member at a time.  An unbatched design (batch
shape ``()``) or a batch of one converts as it is; for a larger batch pass
``member=`` (an index into the batch shape) or ``member="all"`` for a list of
every member in C order.  Anything else is refused with an error that says
so, rather than a silently chosen member.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Signals", "state_space", "signal_names", "to_control", "to_scipy"]


@dataclass(frozen=True)
class Signals:
    """One member's matrices (A, B, C, D) and the names of its states, inputs and outputs."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple


def _batched(system, params: dict) -> tuple:
    """(A, B, C, D, states, inputs, outputs, failed mask) of any supported system, batched."""
    from ..loop.closed_loop import ClosedLoop
    from ..models.model import Model, load_model

    if isinstance(system, (str, bytes, Model)) or hasattr(system, "__fspath__") or _is_module(system):
        model = load_model(system)
        A, B1, B2 = model.state_space(**params)
        C, D2 = model.output_matrices(**params)
        shape = A.shape[:-2]
        B = np.concatenate([B1, B2], axis=-1)
        D = np.concatenate([np.zeros(shape + (C.shape[-2], B1.shape[-1])), D2], axis=-1)
        names = (tuple(model.states), tuple(model.disturbances) + tuple(model.controls), tuple(model.outputs))
        return (A, B, C, D) + names + (np.zeros(shape, dtype=bool),)
    if params:
        raise TypeError(f"parameters ({', '.join(sorted(params))}) are only for a model; "
                        f"a {type(system).__name__} already has its matrices")
    if isinstance(system, ClosedLoop):
        # every input of the loop: its road columns (a delayed column is its track late by
        # system.tracks.delay, which a state-space model cannot hold), then its sensor noises
        states, outputs = tuple(system.state_names), tuple(system.outputs)
        inputs = tuple(system.road_names) + tuple(system.noise_names)
        B = system.B1 if system.B_noise is None else np.concatenate([system.B1, system.B_noise], axis=-1)
        failed = np.asarray(system.outcome.failed)
        if system.A.shape[-1] != len(states) or B.shape[-1] != len(inputs):
            raise ValueError(f"the closed loop has {system.A.shape[-1]} states and {B.shape[-1]} inputs, not the "
                             f"{len(states)} states and {len(inputs)} inputs it names: their names are unknown")
    elif all(hasattr(system, a) for a in ("A", "C", "states", "outputs")) and (
            hasattr(system, "B1") or hasattr(system, "B")):
        B = system.B1 if hasattr(system, "B1") else system.B
        states, outputs = tuple(system.states), tuple(system.outputs)
        inputs = tuple(getattr(system, "inputs", ())) or tuple(system.model.disturbances)
        outcome = getattr(system, "outcome", None)
        failed = np.zeros(system.A.shape[:-2], dtype=bool) if outcome is None else np.asarray(outcome.failed)
    else:
        raise TypeError(f"system must be a model (a catalogue name, a generated file, a Model) with its "
                        f"parameters, a ClosedLoop or a weighted or shaped design; got {type(system).__name__}")
    A, C = system.A, system.C
    D = getattr(system, "D", None)
    if D is None:
        D = np.zeros(C.shape[:-1] + (B.shape[-1],))
    return A, B, C, D, states, inputs, outputs, failed


def _is_module(value) -> bool:
    from types import ModuleType

    return isinstance(value, ModuleType)


def _members(shape: tuple, member) -> list:
    """The batch indices to convert, per the module's batch rule."""
    size = int(np.prod(shape, dtype=int))
    if isinstance(member, str) and member == "all":
        return [tuple(int(i) for i in np.unravel_index(j, shape)) for j in range(size)]
    if member is None:
        if size != 1:
            raise ValueError(f"the system is a batch of shape {shape} ({size} members): pass member=<index> "
                             "for one of them, or member='all' for a list of every member")
        return [(0,) * len(shape)]
    index = (member,) if isinstance(member, (int, np.integer)) else member
    if not (isinstance(index, tuple) and len(index) == len(shape)
            and all(isinstance(i, (int, np.integer)) and not isinstance(i, (bool, np.bool_)) for i in index)):
        raise TypeError(f"member must be None, 'all', an integer or a tuple of {len(shape)} integers "
                        f"(an index into the batch shape {shape}); got {member!r}")
    if not all(-d <= i < d for i, d in zip(index, shape)):
        raise IndexError(f"member {member!r} is out of range for the batch shape {shape}")
    return [tuple(int(i) % d for i, d in zip(index, shape))]


def state_space(system, *, member=None, **params):
    """The matrices and names of ``system`` as :class:`Signals` (a list with ``member="all"``).

    Parameters
    ----------
    system : model (name, path or Model) with ``**params``, ClosedLoop, WeightedSystem or ShapedDesign
    member : None, int, tuple of int or "all"
        Which member of a batch (see the module docstring).
    **params
        The model's parameters, for an open-loop model only.
    """
    A, B, C, D, states, inputs, outputs, failed = _batched(system, params)
    shape = A.shape[:-2]
    out = []
    for index in _members(shape, member):
        if np.broadcast_to(failed, shape)[index]:
            raise ValueError(f"member {index} of the design failed (its matrices are NaN); convert another")
        pick = lambda M: np.array(np.broadcast_to(M, shape + M.shape[-2:])[index], dtype=float)
        out.append(Signals(pick(A), pick(B), pick(C), pick(D), states, inputs, outputs))
    return out if member == "all" else out[0]


def signal_names(system, **params) -> dict:
    """{"states": ..., "inputs": ..., "outputs": ...} of ``system`` (names of every member)."""
    A, B, C, D, states, inputs, outputs, failed = _batched(system, params)
    return {"states": states, "inputs": inputs, "outputs": outputs}


def _control():
    try:
        import control
    except ImportError:
        raise ImportError("to_control needs python-control, which is not installed: pip install control "
                          "(or use to_scipy for scipy.signal.StateSpace)") from None
    return control


def to_control(system, *, member=None, **params):
    """``system`` as ``control.StateSpace`` with state, input and output names.

    Parameters are those of :func:`state_space`.  Returns one
    ``control.StateSpace``, or a list of them with ``member="all"``.
    """
    control = _control()
    parts = state_space(system, member=member, **params)

    def convert(s: Signals):
        return control.ss(s.A, s.B, s.C, s.D, states=list(s.states), inputs=list(s.inputs),
                          outputs=list(s.outputs))

    return [convert(s) for s in parts] if member == "all" else convert(parts)


def to_scipy(system, *, member=None, **params):
    """``system`` as ``scipy.signal.StateSpace`` (continuous time; names by :func:`signal_names`).

    Parameters are those of :func:`state_space`; a list with ``member="all"``.
    """
    from scipy.signal import StateSpace

    parts = state_space(system, member=member, **params)
    convert = lambda s: StateSpace(s.A, s.B, s.C, s.D)
    return [convert(s) for s in parts] if member == "all" else convert(parts)
