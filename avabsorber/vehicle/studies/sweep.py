"""Sweeps over parameter grids: J and r.m.s. of every output, batched.

``sweep(model, control="lqr", W=W, c=c_grid, kd=kd_grid[:, None], ...)`` broadcasts
the parameters and weights (numpy rules) to a grid of shape S, evaluates the
passive or LQR design of every grid point in chunks (memory stays bounded by
``chunk_size`` designs at a time), and returns J (eq. 12 under white road
velocity of intensity W) and the r.m.s. of every named output.

``W`` is a value of the grid like every other: a number or an array that
broadcasts with the parameters (a scalar intensity per grid point, times the
identity on the q disturbances), or ``road.intensity_matrix(M)`` whose batch
axes (all but the last two) broadcast with them.  With q > 1 disturbances a
plain W whose last two axes are q x q and that the parameters do not span is
refused as ambiguous (one matrix or q^2 scalars?).

The intensity is required (no default of W = 1): ``W=...``, or
``road=("iso", "C")`` / ``("paper", "C")`` with the speed ``V`` (a value of the
grid; :func:`~avabsorber.vehicle.road.road_intensity`).

Several roads tied by the wheelbase delay: for a model whose road
contacts lie at several positions along the car (``ROAD_POSITIONS``: a half or
full car), ``V=`` ties them (the rear contacts see the front road
(a + b) / V later, :func:`~avabsorber.vehicle.delay.model_tracks`) and J and
r.m.s. are exact in the delay (:func:`~avabsorber.vehicle.delay.delayed_state_covariance`,
no Pade approximation); W is then the intensity of the road tracks (one for a
half car, left and right for a full car, e.g.
:func:`~avabsorber.vehicle.delay.left_right_intensity`).  ``control="preview"``
(with ``order=``) sweeps the preview LQR instead of the model's LQR.

Per grid point outcomes: ``errors="raise"`` (the default) raises naming the
grid indices of the points that fail (an LQR without a stabilising solution,
or a closed loop that is not Hurwitz); ``errors="nan"`` returns NaN there,
their grid indices and reasons in :attr:`SweepResult.outcome`, and issues one
:class:`~avabsorber.numerics.outcome.BatchMemberWarning` for the whole sweep.
An empty grid (an axis of length 0) gives an empty result.

Distributed: pass ``client=`` (a ``dask.distributed.Client``) to evaluate the
chunks on a Dask cluster (the grid's definition is scattered once, every task
cuts its own chunk: no array travels in the task graph), or give any parameter
as a ``dask.array`` to get lazy Dask results (optional extra
``avabsorber[dask]``).  ``examples/dask_cluster.py`` runs a sweep, a
many-start optimisation and a Pareto front on one client.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...numerics._checks import _array, _flag, _real_option
from ...numerics._parallel import _check_client
from ...numerics._progress import _check_progress, _progress
from ...numerics.outcome import BatchOutcome, _check_errors, _quiet_members, _warn
from ..designs.design import design as _loop_of
from ..models.model import load_model
from ..roads.tracks import RoadTracks
from ..loop.h2 import _rms
from ..roads.road import IntensityMatrix, _count, _given_intensity, _refuse_ambiguous_square

__all__ = ["SweepResult", "sweep"]


@dataclass(frozen=True)
class SweepResult:
    """J and r.m.s. over a grid of shape ``shape`` (numpy or Dask arrays).

    Attributes
    ----------
    J : ndarray, shape ``shape``
        J of eq. (12) at every grid point (NaN where it failed).
    rms : dict
        {output name: ndarray of shape ``shape``}.
    shape : tuple
        The grid's shape.
    active : bool
        LQR designs (True) or u = 0 (False).
    outcome : BatchOutcome or None
        The grid points that failed and why (indices of the grid); None for
        lazy (Dask array) results, whose failed points are NaN.
    control : str
        "passive", "lqr" or "preview".
    delayed : bool
        The road contacts were tied by the wheelbase delay at the grid's V
        (J and r.m.s. exact in the delay).
    """

    J: object
    rms: dict
    shape: tuple
    active: bool
    outcome: BatchOutcome | None = None
    control: str = "passive"
    delayed: bool = False


@dataclass(frozen=True)
class _Mode:
    """How every grid point is designed and evaluated (picklable, for workers).

    control: "passive", "lqr" or "preview"; delayed: the road contacts are
    tied by the wheelbase delay at the grid's V (the last column), evaluated
    exactly (:func:`~avabsorber.vehicle.delay.delayed_state_covariance`);
    order: the Pade order of a preview design's internal road filter.
    """

    control: str
    rtol: float = 1e-10
    delayed: bool = False
    order: int | None = None

    @property
    def active(self) -> bool:
        return self.control != "passive"


def _evaluate(model_ref, mode: _Mode, names: tuple, columns: list, W, errors: str = "raise") -> tuple:
    """J and r.m.s. for flat columns of values (V last, if a column) and intensities W.

    Returns ((size, 1 + p) array, outcome over the flat chunk); no warning.
    """
    model = load_model(model_ref)
    values = dict(zip(names, columns))
    V = values.pop("V", None)  # the speed: for the delay only (W already holds a road's intensity)
    with _quiet_members():
        if mode.delayed:
            C, w, X, outcome = _delayed(model, mode, V, values, W, errors)
            Y = C @ X @ np.swapaxes(C, -1, -2)
            J = np.einsum("...i,...ii->...", w, Y)
            rms = dict(zip(model.outputs, np.moveaxis(_rms(Y), -1, 0)))
        else:
            options = {"rtol": mode.rtol} if mode.active else {}
            design = _loop_of(model, "lqr" if mode.active else "passive", errors=errors, **options, **values)
            X, outcome = design.state_covariance(W, return_outcome=True)
            J = design.J(X=X, errors="nan")
            rms = design.rms(X=X, errors="nan")
    return np.stack([J] + [rms[o] for o in model.outputs], axis=-1), outcome


def _delayed(model, mode: _Mode, V, values: dict, W, errors: str) -> tuple:
    """(C, weights, exact state covariance, outcome) of the designs of a flat chunk at speeds V.

    The contacts' delays come from the model's road positions
    (:func:`~avabsorber.vehicle.delay.model_tracks`); passive and LQR designs
    are those of the model (the LQR gain ignores the delay), a preview design
    is :func:`~avabsorber.vehicle.delay.preview_lqr_design` under the exact
    delay (its Pade states the controller's filter of the front road).
    """
    from ..loop.delayed_covariance import _flat_delayed_covariance
    from ..roads.tracks import model_tracks

    # a single point (the bisection of a failed chunk) as a batch of one: the exact route works on flat batches
    values = {k: np.atleast_1d(v) for k, v in values.items()}
    V = np.atleast_1d(V)
    if isinstance(W, IntensityMatrix):
        W = IntensityMatrix(W.value[None]) if W.value.ndim == 2 else W
    else:
        W = np.atleast_1d(W)
    tracks = model_tracks(model, V, **values)
    if mode.control == "preview":
        loop = _loop_of(model, "preview", tracks=tracks, order=mode.order, errors=errors, rtol=mode.rtol, **values)
        A, B, C, tracks = loop.A, loop.B1, loop.C, loop.tracks
    else:
        options = {"rtol": mode.rtol} if mode.active else {}
        loop = _loop_of(model, "lqr" if mode.active else "passive", errors=errors, **options, **values)
        A, B, C = loop.A, loop.B1, loop.C
    size = int(np.prod(loop.shape, dtype=int))
    flat = RoadTracks(tracks.track, np.broadcast_to(tracks.delay, (size, tracks.r)))
    X, outcome = _flat_delayed_covariance(np.broadcast_to(A, (size,) + A.shape[-2:]),
                                          np.broadcast_to(B, (size,) + B.shape[-2:]), flat, W, errors)
    return C, loop.output_weights, X, loop.outcome.merge(outcome)


def _is_dask(value) -> bool:
    return type(value).__module__.startswith("dask.array")


def sweep(model, *, control: str | None = None, active: bool | None = None, W=None, road=None, V=None,
          order: int | None = None,
          chunk_size: int = 4096, progress=None, client=None, errors: str = "raise", rtol: float = 1e-10,
          **values) -> SweepResult:
    """Evaluate J and r.m.s. over a broadcast grid of parameters, weights, W and V.

    Parameters
    ----------
    model : str, path or Model
    control : {"passive", "lqr", "preview"}
        u = 0, the model's LQR (its gain ignores any delay), or with a delay
        the preview LQR of the Pade-augmented plant
        (``design(model, "preview", ...)``), which needs ``order``.
    active : bool, optional
        Deprecated (warns): ``active=True`` is ``control="lqr"``,
        ``active=False`` ``control="passive"``.
    W : float, array_like or IntensityMatrix
        Two-sided intensity of the road velocity [m^2/s], a value of the grid
        (see the module docstring).  Required, unless ``road`` is given.
    road : tuple (source, class), optional
        Instead of W: ``("iso", "C")`` or ``("paper", "C")`` at the speeds V
        (:func:`~avabsorber.vehicle.road.road_intensity`).
    V : float or array_like, optional
        Speed [m/s], a value of the grid.  For a model whose road contacts
        lie at several positions along the car (``ROAD_POSITIONS``), the
        contacts are tied by the wheelbase delay at V and J and r.m.s. are
        exact in it; then W is the intensity of the model's road *tracks*
        (one for a half car, left and right for a full car).
    order : int, optional
        The Pade order of the preview controller's road filter.
    chunk_size : int
        Designs evaluated at a time (the results do not depend on it).
    progress : None, bool or callable(done, total)
        A progress bar over the chunks on standard error: None (default) at a
        terminal or in a notebook once the sweep has run for a second,
        nothing otherwise; True or False force it on or off; a callable is
        called with (chunks done, chunks) instead
        (``avabsorber.numerics._progress``).
    client : dask.distributed.Client, optional
        Evaluate the chunks on this cluster.  The grid's definition (its
        values before broadcasting) is scattered to the workers once and each
        task is sent the bounds of its chunk, which it cuts there; the
        results are those of the same sweep without a client, bit for bit.
    errors : {"raise", "nan"}
        What a grid point that fails does (see the module docstring).
    rtol : float
        Relative residual accepted from the Riccati solver of an LQR design
        (:func:`~avabsorber.vehicle.design.lqr_design`); unused when passive.
    **values
        Every parameter and weight of the model, scalars or arrays.

    Returns
    -------
    SweepResult
        J and the r.m.s. of every output over the grid, and the outcome.
    """
    model = load_model(model)
    control = _sweep_control(control, active)
    errors = _check_errors(errors)
    rtol = _real_option("rtol", rtol)
    chunk_size = _count("chunk_size", chunk_size)
    _check_progress(progress)
    _check_client(client)
    model.split_values(values)  # names the unknown or missing ones
    if "V" in model.parameters:
        raise ValueError(f"{model.name}: a parameter is named 'V', which sweep reserves for the speed")
    delayed = V is not None and _has_delay(model)
    mode = _sweep_mode(model, control, order, rtol, delayed)
    if V is not None and not delayed and road is None:
        raise TypeError(f"sweep: V (speed) has no effect on {model.name}: its road contacts are not at several "
                        "positions along the car (no wheelbase delay) and no road=(source, class) is given")
    names = tuple(model.parameters + model.weights)
    model_ref = model.source  # picklable: workers load the model again
    q = _tracks_q(model) if delayed else len(model.disturbances)
    if any(_is_dask(a) for a in (V, road)) or ((V is not None or road is not None)
                                               and any(_is_dask(values[n]) for n in names)):
        raise TypeError("sweep: V= and road= are not supported with Dask array values; give NumPy arrays")
    if V is not None:
        V = _array("V (vehicle speed, m/s)", V, 0)
        values = dict(values, V=V)
    W = _given_intensity(W, road, V if road is not None else None, "sweep")
    if delayed:
        names = names + ("V",)

    arrays, W_batch, W_core, shape = _grid(names, values, W, q)
    if any(_is_dask(a) for a in arrays) or _is_dask(W_batch):
        if isinstance(W, IntensityMatrix):
            raise TypeError("W=intensity_matrix(...) is not supported with Dask array values; "
                            "give a scalar intensity or an array of them")
        return _sweep_dask_arrays(model, model_ref, mode, W_batch, names, arrays, errors)
    size = int(np.prod(shape, dtype=int))
    if size == 0:
        empty = np.empty(shape)
        return SweepResult(empty, {o: np.empty(shape) for o in model.outputs}, shape, control != "passive",
                           BatchOutcome.none(shape), mode.control, delayed)
    grid = _Grid(tuple(arrays), W_batch, W_core, isinstance(W, IntensityMatrix), shape)
    starts = list(range(0, size, chunk_size))
    with _progress(progress, len(starts), "sweep", "chunk") as bar:
        out, outcome = _run_chunks(model, model_ref, mode, names, grid, starts, chunk_size, errors, client, bar)
    _warn("sweep", outcome)
    return SweepResult(out[..., 0], {o: out[..., i + 1] for i, o in enumerate(model.outputs)},
                       shape, control != "passive", outcome, mode.control, delayed)


def _has_delay(model) -> bool:
    """True for a model whose road contacts lie at more than one position along the car."""
    positions = tuple(getattr(model.module, "ROAD_POSITIONS", ()) or ())
    return len(positions) == len(model.disturbances) and all(positions) and len(set(positions)) > 1


def _tracks_q(model) -> int:
    """The number of road tracks of a model with road positions (contacts per position)."""
    positions = tuple(model.module.ROAD_POSITIONS)
    counts = {positions.count(p) for p in positions}
    if len(counts) > 1:
        raise ValueError(f"{model.name}: its road contacts at the positions {positions} are not the same number "
                         "at each position, so the tracks are not known; use delay.wheelbase_design(track=...)")
    return counts.pop()


def _sweep_control(control, active) -> str:
    """The control from ``control=``, or from the deprecated ``active=`` (with a warning)."""
    if active is not None:
        from ..loop.closed_loop import _deprecated

        active = _flag("active", active)
        _deprecated("sweep(active=...)", "sweep(control='passive' or 'lqr')", stacklevel=4)
        if control is None:
            return "lqr" if active else "passive"
        if not active:
            raise TypeError(f"sweep: control={control!r} is for active designs (active=True); a passive sweep has none")
    if control is None:
        raise TypeError("sweep: control= is required: 'passive', 'lqr' or 'preview'")
    if control not in ("passive", "lqr", "preview"):
        raise ValueError(f"control must be 'passive', 'lqr' or 'preview'; got {control!r}")
    return control


def _sweep_mode(model, control: str, order, rtol: float, delayed: bool) -> _Mode:
    if control == "preview":
        if not delayed:
            raise TypeError("sweep: control='preview' previews the wheelbase delay: give V (the speed) for a model "
                            "whose road contacts lie at several positions (ROAD_POSITIONS)")
        if order is None:
            raise TypeError("sweep: control='preview' needs order= (the Pade order of its road filter, e.g. 4)")
        from ..designs.pade import _order

        order = _order(order)
    elif order is not None:
        raise TypeError("sweep: order= is the Pade order of a preview controller; it is only for control='preview'")
    return _Mode(control, rtol, delayed, order)


def _value(name: str, value) -> object:
    """A grid value checked like every input (real, finite, no bool/None/str); a Dask array by its dtype only."""
    if _is_dask(value):
        if value.dtype.kind not in "iuf":
            raise TypeError(f"{name} must be a real array; got a Dask array of dtype {value.dtype}")
        return value
    return _array(name, value, 0)


def _grid(names: tuple, values: dict, W, q: int) -> tuple:
    """The checked values, W as (batch array, core shape) and the grid's shape; named errors."""
    arrays = [_value(n, values[n]) for n in names]
    if _is_dask(W):
        W_batch, W_core = _value("W (noise intensity)", W), ()
    else:
        W_batch, W_core = _grid_intensity(W, q)
    try:
        values_shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        values_shape = None  # they do not broadcast: named below
    if values_shape is not None:
        _refuse_ambiguous_square(W, q, values_shape)
    shapes = [tuple(a.shape) for a in arrays] + [tuple(W_batch.shape[: W_batch.ndim - len(W_core)])]
    try:
        shape = np.broadcast_shapes(*shapes)
    except ValueError:
        desc = ", ".join(f"{n} {a}" for n, a in zip(names + ("W",), shapes))
        raise ValueError(f"sweep values do not broadcast to one grid: {desc}") from None
    return arrays, W_batch, W_core, shape


@dataclass(frozen=True)
class _Grid:
    """The small definition of a grid: its values before broadcasting, from which any chunk is cut.

    ``arrays`` broadcast to ``shape`` (numpy rules), ``W_batch`` to ``shape + W_core``; ``matrix``: W is
    an :class:`~avabsorber.vehicle.road.IntensityMatrix`.  Workers are sent this (once) and the bounds
    of their chunks, never the chunks themselves.
    """

    arrays: tuple
    W_batch: np.ndarray
    W_core: tuple
    matrix: bool
    shape: tuple

    def chunk(self, start: int, stop: int) -> tuple:
        """(flat columns, intensities) of the grid points start .. stop - 1 (C order)."""
        shape = self.shape or (1,)  # a single point as a batch of one
        where = np.unravel_index(np.arange(start, stop), shape)
        columns = [np.broadcast_to(a, shape)[where] for a in self.arrays]
        W = np.broadcast_to(self.W_batch, shape + self.W_core)[where]
        return columns, (IntensityMatrix(np.ascontiguousarray(W)) if self.matrix else W)


def _evaluate_chunk(model_ref, mode: _Mode, names: tuple, grid: _Grid, start: int, stop: int, errors: str) -> tuple:
    """:func:`_evaluate` of the grid points start .. stop - 1, cut from ``grid`` where it runs (a worker)."""
    return _evaluate(model_ref, mode, names, *grid.chunk(start, stop), errors)


def _run_chunks(model, model_ref, mode, names, grid: _Grid, starts, chunk_size, errors, client, bar) -> tuple:
    """Evaluate every chunk (here or on ``client``); return (grid of J and r.m.s., grid outcome).

    ``mode`` is a :class:`_Mode`.  On a client the grid's definition is scattered once and every task
    gets the bounds of its chunk, so that the task graph stays small whatever the grid's size.
    """
    shape = grid.shape
    size = int(np.prod(shape, dtype=int))
    stops = [min(size, s + chunk_size) for s in starts]
    if client is not None:
        definition = client.scatter(grid, broadcast=True)
        n = len(starts)
        futures = client.map(_evaluate_chunk, [model_ref] * n, [mode] * n, [names] * n, [definition] * n,
                             starts, stops, [errors] * n, pure=False)
        runs = [fut.result for fut in futures]
    else:
        runs = [lambda s0=s0, s1=s1: _evaluate_chunk(model, mode, names, grid, s0, s1, errors)
                for s0, s1 in zip(starts, stops)]
    parts, failed, reasons = [], np.zeros(size, dtype=bool), {}
    for run, s0, s1 in zip(runs, starts, stops):
        part, outcome = _located(run, model, mode, names, lambda s0=s0, s1=s1: grid.chunk(s0, s1),
                                 _in_grid(s0, shape))
        parts.append(part)
        _collect(outcome, s0, shape, failed, reasons)
        bar.advance()
    out = np.concatenate(parts, axis=0).reshape(shape + (parts[0].shape[-1],))
    return out, BatchOutcome(failed.reshape(shape), reasons)


def _grid_intensity(W, q: int) -> tuple:
    """W as (array of grid batch shape, core shape): () for scalar intensities, (q, q) for a matrix."""
    if isinstance(W, IntensityMatrix):
        if W.q != q:
            raise ValueError(f"W (intensity matrix) must be {q} x {q} for the {q} disturbance(s) of the model; "
                             f"got shape {W.value.shape}")
        return W.value, (q, q)
    w = _array("W (noise intensity)", W, 0)
    if (w < 0).any():
        raise ValueError(f"W (noise intensity) must be finite and nonnegative; got {W!r}")
    return w, ()


def _collect(outcome: BatchOutcome, start: int, shape: tuple, failed: np.ndarray, reasons: dict) -> None:
    """Merge a chunk's outcome (flat chunk indices) into the grid's."""
    local = np.flatnonzero(np.asarray(outcome.failed).reshape(-1))
    failed[start + local] = True
    for key, why in outcome.reasons.items():
        j = key[0] if key else 0
        reasons[tuple(int(i) for i in np.unravel_index(start + j, shape))] = why


def _grid_index(flat: int, shape: tuple) -> tuple:
    return tuple(int(i) for i in np.unravel_index(flat, shape))


def _in_grid(start: int, shape: tuple) -> Callable:
    """Grid index of member j of the flat chunk that starts at ``start``."""
    return lambda j: _grid_index(start + j, shape)


def _in_block(offset: tuple, block: tuple) -> Callable:
    """Grid index of member j of a Dask block of shape ``block`` at ``offset`` (C order inside it)."""
    return lambda j: tuple(int(o + i) for o, i in zip(offset, np.unravel_index(j, block)))


def _located(run: Callable, model, mode, names, data: Callable, where: Callable) -> tuple:
    """``run()``; if it raises, raise the same error type naming grid indices, not the chunk's.

    ``data()`` gives the chunk's (columns, W), needed only then.

    Members that fail for a solver (not Hurwitz, not stabilisable) are found by
    evaluating the chunk again with errors="nan"; any other error (a parameter
    out of range) by bisecting the chunk for its first failing point.  ``mode``
    is a :class:`_Mode`.
    """
    try:
        return run()
    except (ValueError, TypeError, ArithmeticError) as exc:
        error = exc
    columns, W = data()
    try:
        _, outcome = _evaluate(model, mode, names, columns, W, "nan")
    except Exception:
        outcome = None
    if outcome is not None and not outcome.ok:
        local = np.flatnonzero(np.asarray(outcome.failed).reshape(-1))
        grid = [where(int(j)) for j in local]
        shown = ", ".join(str(g[0]) if len(g) == 1 else str(g) for g in grid[:8])
        more = f" and {len(grid) - 8} more" if len(grid) > 8 else ""
        first = outcome.reasons.get(outcome.indices[0], "failed")
        message = (f"sweep: failed at grid {'index' if len(grid) == 1 else 'indices'} {shown}{more}: {first}; "
                   "pass errors='nan' to get NaN there and the other points")
    else:
        lo, hi = 0, len(columns[0])  # the first failing member lies in [lo, hi)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            try:
                _evaluate(model, mode, names, [c[lo:mid] for c in columns], _slice(W, lo, mid), "raise")
                lo = mid
            except Exception:
                hi = mid
        try:
            # scalars, so that the message has no batch index of its own
            single_W = IntensityMatrix(W.value[lo]) if isinstance(W, IntensityMatrix) else W[lo]
            _evaluate(model, mode, names, [c[lo] for c in columns], single_W, "raise")
            detail = str(error)
        except Exception as single:
            detail = str(single)
        message = f"sweep: at grid index {where(lo)}: {detail}"
    try:
        raised = type(error)(message)
    except Exception:  # an error type that does not take one message
        raised = ValueError(message)
    raise raised from None


def _slice(W, lo: int, hi: int):
    return IntensityMatrix(W.value[lo:hi]) if isinstance(W, IntensityMatrix) else W[lo:hi]


def _sweep_dask_arrays(model, model_ref, mode, W, names, checked, errors) -> SweepResult:
    """Lazy results: every block is a flat sweep; failed points are NaN (errors="nan") or raise on compute.

    ``checked`` are the values (and ``W`` the intensity) already checked by :func:`_grid`.
    """
    import dask.array as da

    names = names + ("W",)
    arrays = da.broadcast_arrays(*(da.asarray(a).astype(float) for a in list(checked) + [W]))
    arrays = da.core.unify_chunks(*[x for a in arrays for x in (a, tuple(range(a.ndim)))])[1]
    p = len(model.outputs)

    def block(*cols, block_info=None):
        shape = cols[0].shape
        flat = [c.reshape(-1) for c in cols]
        # errors name grid indices, not the block's: its offset in the grid
        offset = tuple(lo for lo, _ in block_info[0]["array-location"]) if block_info else (0,) * len(shape)
        run = lambda: _evaluate(model_ref, mode, names[:-1], flat[:-1], flat[-1], errors)
        res, _ = _located(run, model_ref, mode, names[:-1], lambda: (flat[:-1], flat[-1]),
                          _in_block(offset, shape))
        return res.reshape(shape + (1 + p,))

    out = da.map_blocks(block, *arrays, new_axis=arrays[0].ndim, chunks=arrays[0].chunks + ((1 + p,),),
                        dtype=float)
    return SweepResult(out[..., 0], {o: out[..., i + 1] for i, o in enumerate(model.outputs)},
                       tuple(arrays[0].shape), mode.active, None, mode.control, False)
