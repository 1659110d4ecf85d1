"""Pareto fronts of comfort, road holding and travel: each point an optimised design.

For weights w on the simplex (sum w_i = 1), :func:`pareto_front` minimises the
weighted sum of the outputs' variances, each divided by its variance at the
reference design (so the weights compare like with like, free of units),

    F_w(theta) = sum_i w_i var(y_i; theta) / var(y_i; theta_ref),

over the varied parameters (by default the passive absorber's kd, cd, c), with
:func:`~avabsorber.vehicle.optimisation.optimise` from the reference design.  The
optimum of every weighting is a point of the trade-off surface; the points
that no other point dominates in all three r.m.s. values form the front.
:func:`pareto_figure` plots comfort against road holding and against travel
(matplotlib ``Figure`` objects, never pyplot's state).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..numerics._parallel import _check_client
from ..numerics._progress import _check_progress, _progress
from ..vehicle.designs.design import design as _loop_of
from ..vehicle.models.model import load_model
from ..vehicle.studies.optimisation import optimise

__all__ = ["OUTPUTS", "ParetoFront", "weight_grid", "pareto_front", "nondominated", "pareto_figure",
           "write_pareto_figure"]

# Comfort, road holding, travel of the paper's absorber model.
OUTPUTS = ("sprung_acceleration", "tyre_deflection", "absorber_stroke")


@dataclass(frozen=True)
class ParetoFront:
    """Optimised designs over a grid of weights.

    Attributes
    ----------
    outputs : tuple of str
        The k outputs traded off.
    weights : ndarray, shape (M, k)
        The weighting of each point (rows sum to 1).
    rms : ndarray, shape (M, k)
        r.m.s. of each output at each point's optimum, under the noise intensity W.
    parameters : ndarray, shape (M, V)
        The optimum of each point (columns ``vary``).
    vary : tuple of str
    reference_rms : ndarray, shape (k,)
        r.m.s. at the reference design (the normalisation).
    front : ndarray of bool, shape (M,)
        Points no other point dominates (:func:`nondominated`).
    converged : ndarray of bool, shape (M,)
    units : tuple of str
    """

    outputs: tuple
    weights: np.ndarray
    rms: np.ndarray
    parameters: np.ndarray
    vary: tuple
    reference_rms: np.ndarray
    front: np.ndarray
    converged: np.ndarray
    units: tuple


def weight_grid(k: int = 3, divisions: int = 4, *, interior: bool = True) -> np.ndarray:
    """Weights on the simplex: every (i_1, ..., i_k) / divisions with sum i = divisions, shape (M, k).

    With ``interior`` (the default) every weight is positive (a zero weight would leave its output free
    to grow to a bound): the lattice points of ``divisions + k`` shifted by one.
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 2:
        raise ValueError(f"k must be an integer of at least 2 outputs; got {k!r}")
    if isinstance(divisions, bool) or not isinstance(divisions, int) or divisions < 1:
        raise ValueError(f"divisions must be a positive integer; got {divisions!r}")
    n = divisions + (k if interior else 0)
    rows = [c for c in itertools.product(range(n + 1), repeat=k) if sum(c) == n and (min(c) > 0 or not interior)]
    return np.array(rows, dtype=float) / n


def nondominated(points: np.ndarray) -> np.ndarray:
    """Mask of the rows of ``points`` (M, k), all minimised, that no other row dominates
    (no worse in every column and better in one)."""
    P = np.asarray(points, dtype=float)
    if P.ndim != 2:
        raise ValueError(f"points must be a finite array of shape (M, k); got shape {P.shape}")
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():  # NaN compares false both ways: such a row would be on the front
        raise ValueError(f"points must be a finite array of shape (M, k); got NaN or inf in row {int(np.argmax(bad))}")
    no_worse = (P[None, :, :] <= P[:, None, :]).all(axis=-1)  # [i, j]: j no worse than i everywhere
    better = (P[None, :, :] < P[:, None, :]).any(axis=-1)
    return ~(no_worse & better).any(axis=1)


def pareto_front(model="absorber", vary=("kd", "cd", "c"), outputs=OUTPUTS, weights=None, *, W, bounds=None,
                 control: str | None = None, design: str | None = None, client=None, progress=None,
                 **values) -> ParetoFront:
    """Optimise the weighted sum of normalised variances for each weighting; see the module docstring.

    Parameters
    ----------
    model : str, path or Model
    vary : sequence of str
        Parameters optimised at every point (their given values are the reference design and the start).
    outputs : sequence of str
        The outputs traded off (default comfort, road holding, absorber travel).
    weights : array_like (M, k), optional
        Nonnegative weightings, one row per point (normalised to sum 1); by default
        :func:`weight_grid` of k outputs (15 interior points for k = 3).
    W : float
        Road-velocity intensity [m^2/s] on every road (required: the r.m.s. values
        scale with sqrt(W), the optima do not), e.g. ``road.road_intensity(("iso", "C"), 25.0)``;
        the optimiser takes a scalar intensity.
    bounds, control
        As in :func:`~avabsorber.vehicle.optimisation.optimise` (noise through the roads).
    design : str, optional
        Deprecated name of ``control`` (warns).
    client : dask.distributed.Client, optional
        Optimise the points on this cluster, one task per weighting (sent the
        model's name or path, the weighting and the values; as
        :func:`~avabsorber.vehicle.sweep.sweep` and
        :func:`~avabsorber.vehicle.optimisation.optimise` take it).  The
        front equals the one computed without a client, bit for bit.
    progress : None, bool or callable(done, total)
        A progress bar of the points optimised: None (default) at a terminal
        or in a notebook once the run has taken a second, nothing otherwise;
        True or False force it on or off; a callable is called with (points
        done, points) instead.
    **values
        Every parameter (and weight for ``control="lqr"``) of the model.
    """
    model = load_model(model)
    if W is None:
        raise TypeError("pareto_front: W (road-velocity intensity, m^2/s) is required: the r.m.s. values scale "
                        "with it; e.g. road.road_intensity(('iso', 'C'), 25.0)")
    if isinstance(outputs, str):
        raise TypeError(f"outputs must be a sequence of at least two output names of {model.name}; got str "
                        f"{outputs!r}")
    outputs = tuple(outputs)
    for name in outputs:
        model.output_index(name)  # a KeyError naming the model's outputs
    if len(outputs) < 2 or len(set(outputs)) != len(outputs):
        raise ValueError(f"outputs must be at least two distinct outputs of {model.name}; got {list(outputs)}")
    expected = (f"weights must be nonnegative and finite, of shape (M, {len(outputs)}), each row with a "
                "positive weight")
    try:
        w = weight_grid(len(outputs)) if weights is None else np.array(weights, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{expected}; got {type(weights).__name__} {weights!r:.60}") from None
    if w.ndim != 2 or w.shape[1] != len(outputs) or not np.isfinite(w).all() or (w < 0).any() \
            or not (w.sum(axis=1) > 0).all():
        raise ValueError(f"{expected}; got shape {w.shape}")
    w = w / w.sum(axis=1, keepdims=True)
    design = _control_of(control, design)
    _check_client(client)
    _check_progress(progress)
    reference = _variances(model, outputs, design, W, values)
    objectives = [{o: float(wi / v) for o, wi, v in zip(outputs, row, reference) if wi > 0} for row in w]
    point = (list(vary), bounds, design, W, values, outputs)
    with _progress(progress, len(w), "pareto_front", "point") as bar:
        if client is None:
            points = []
            for objective in objectives:
                points.append(_point(model, objective, *point))
                bar.advance()
        else:
            futures = client.map(_point, [model.source] * len(w), objectives, *([p] * len(w) for p in point),
                                 pure=False)
            points = []
            for fut in futures:
                points.append(fut.result())
                bar.advance()
    rms, params, converged = (list(column) for column in zip(*points))
    rms = np.array(rms)
    units = tuple(model.output_units[model.output_index(o)] if model.output_units else "" for o in outputs)
    return ParetoFront(outputs, w, rms, np.array(params), tuple(vary), np.sqrt(reference), nondominated(rms),
                       np.array(converged), units)


def _point(model, objective: dict, vary: list, bounds, design: str, W, values: dict, outputs: tuple) -> tuple:
    """One point of the front (here or on a worker): (r.m.s. of the outputs, optimum, converged)."""
    model = load_model(model)
    r = optimise(model, vary, bounds, objective, control=design, W=W, progress=False, **values)
    b = r.best
    return np.sqrt(_variances(model, outputs, design, W, r.values(b))), r.x[b], bool(r.converged[b])


def _control_of(control, design) -> str:
    """``control``, or its deprecated name ``design`` (with a warning); "passive" by default."""
    from ..vehicle.loop.closed_loop import _control_or_old

    return _control_or_old("pareto_front", control, "design", design)


def _variances(model, outputs, design, W, values) -> np.ndarray:
    """Each output's variance at ``values``: the design's r.m.s. squared (as the optimiser's objective)."""
    if design not in ("passive", "lqr"):
        raise ValueError(f"control must be 'passive' or 'lqr'; got {design!r}")
    rms = _loop_of(model, design, **values).rms(W=W)
    return np.array([float(rms[name]) ** 2 for name in outputs])


def pareto_figure(front: ParetoFront, title: str = ""):
    """Comfort against road holding and against travel (r.m.s.), the front highlighted: a ``Figure``."""
    import matplotlib
    from matplotlib.figure import Figure

    from .figures import RC

    with matplotlib.rc_context(RC):
        fig = Figure(figsize=(9.0, 3.8))
        axes = fig.subplots(1, len(front.outputs) - 1)
        axes = np.atleast_1d(axes)
        x0 = front.rms[:, 0]
        for ax, j in zip(axes, range(1, len(front.outputs))):
            ax.scatter(front.rms[~front.front, j], x0[~front.front], s=14, color="0.7", label="dominated")
            sc = ax.scatter(front.rms[front.front, j], x0[front.front], s=22, c=front.weights[front.front, 0],
                            cmap="viridis", vmin=0, vmax=1, label="Pareto front")
            ax.scatter([front.reference_rms[j]], [front.reference_rms[0]], marker="x", s=50, color="black",
                       label="reference design")
            ax.set_xlabel(f"r.m.s. {front.outputs[j].replace('_', ' ')} [{front.units[j]}]")
            ax.set_ylabel(f"r.m.s. {front.outputs[0].replace('_', ' ')} [{front.units[0]}]")
            ax.legend(fontsize=7)
        fig.colorbar(sc, ax=axes.tolist(), label=f"weight on {front.outputs[0].replace('_', ' ')}")
        fig.suptitle(title or f"Pareto front: each point optimises {', '.join(front.vary)} for a weighting")
    return fig


def write_pareto_figure(front: ParetoFront, path, title: str = "") -> Path:
    """Save :func:`pareto_figure` as a PNG at ``path``; returns the path."""
    import matplotlib

    from .figures import RC

    path = Path(path)
    with matplotlib.rc_context(RC):
        pareto_figure(front, title).savefig(path)
    return path
