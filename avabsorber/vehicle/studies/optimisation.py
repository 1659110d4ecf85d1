"""Gradient-based H2 design: the parameters of a model that minimise a variance measure.

:func:`optimise` varies some parameters of a model (the others fixed) within
bounds and minimises, under white noise of intensity W entering through a
chosen input channel,

    F(theta) = sum_i w_i (C X C^T)_ii,    A X + X A^T + B_n W B_n^T = 0,

the H2 form of eq. (12): ``objective="J"`` is the model's J (the weights
w_i of its cost, the control force included for an LQR design),
``"var:<output>"`` the variance of one output, a mapping ``{output: w_i}``
a weighted sum of variances.  The noise input B_n is the model's road
columns B1 (the default, every road; or the name of one disturbance), an
actuator's column of B2 used as a white-noise force with the loop open
(u = 0: a passive design), or a fixed combination ``{channel: coefficient}``
of such columns (one white noise through several channels: base
acceleration a on an undamped primary is -M a on the primary and -m a on
the absorber, relative to the base).  So the classical absorber problems
are ordinary layout files (``examples/layouts/``).  ``design="lqr"`` closes
the loop with the LQR gain of the model's cost at every step (eqs. 12-16);
its weights may then be varied too (they move the gain).  ``"aw:<output>"``
is the ISO 2631-1 a_w of an acceleration output (its weighted variance's
exact gradient, d a_w = d a_w^2 / (2 a_w)).

Constraints (``constraints=``, :class:`Constraint`): r.m.s., variance, a_w or
exceedance probability of outputs below bounds, several at once, each
enforced as the variance bound it is equivalent to.  They are solved by an
augmented Lagrangian around the same batched projected BFGS
(:mod:`avabsorber.numerics.augmented`: every start its own multipliers and
penalty), with the constraints' exact gradients; a start reports its
constraint values, the active ones ("CONVERGENCE on constraint ...") and
whether it is feasible ("INFEASIBLE: ..." otherwise, never converged).

Method: a projected BFGS method (Bertsekas 1982, with Powell's damped BFGS
update), vectorised across the starts in numpy: every start has its own
point, Hessian approximation, active set of bounds, backtracking line search
and verdict, and every round of the method evaluates one trial point of
every still-running start in one batched call of the model (the generated
functions, Lyapunov and Riccati solvers are batched): the calls are those
of the start that needs the most, not their sum (benchmarks/optimise.py:
46 for 1000 starts of the paper's absorber, 24 for one).  Positive parameters (bounds above
zero) vary as log(theta), so that a stiffness and a damping are equally
scaled; a parameter whose lower bound is 0 (a damping) varies as
theta / upper bound.  F is divided by its value at the start, so the
tolerances are relative and free of the units.  A trial point where the
design fails (an undamped mode at a damping bound of 0, no LQR solution) is
rejected and the line search backtracks from it; where F changes by no more
than its rounding, a step is judged by the exact gradients (the trapezoid of
the chord), so that a start converges to the gradient's accuracy, not F's.
A start is reported converged only where its projected gradient is small
(see ``avabsorber.numerics.bfgs._verdicts``); a stalled line search elsewhere is not convergence.
The starts must fit one batched evaluation in memory (``_MEMORY_BUDGET``,
estimated per design from the model's size): more are refused, by name.

The gradient is exact: :mod:`.gradient`'s (one adjoint Lyapunov solve
for a passive J, none for an LQR J, the gain's derivative for variances of
an LQR loop) for noise through the roads; for noise through actuators
(a passive design, B1 replaced by B_n) the same adjoint formula here,
from the model's generated derivatives of A, B1, B2 and C.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ...numerics._checks import _MEMORY_BUDGET, _count
from ...numerics._parallel import _check_client
from ...numerics._progress import _check_progress, _progress
from ...numerics.augmented import _minimise_constrained
from ...numerics.bfgs import _minimise, _projected_gradient, _verdicts
from ...numerics.outcome import _quiet_members
from .gradient import J_gradient, h2_cost_gradient, variance_gradient, weighted_variance_gradient
from ..models.model import Model, load_model
from ..roads.road import intensity_matrix

__all__ = ["DESIGNS", "Constraint", "OptimisationResult", "optimise"]

DESIGNS = ("passive", "lqr")
_NONNEGATIVE_KINDS = ("damping", "inertance")  # the layout's parameter kinds that may be zero
_DEFAULT_SPAN = 10.0  # default bounds: value / 10 to value * 10
# One batched evaluation needs at most about _BYTES_PER_DESIGN (n + p)^2 (8 V + 24) bytes per design (n
# states, p outputs, V varied: the matrices, their V derivatives, the Lyapunov and Riccati solutions,
# the gains' derivatives for variances of an LQR loop, the solvers' work; measured up to 0.55 of it
# for the full car with absorbers, and tests/test_optimise.py checks it bounds the measured peak);
# the starts of one call must fit _MEMORY_BUDGET (the runtime's one budget, numerics._checks).
_BYTES_PER_DESIGN = 8


@dataclass(frozen=True)
class OptimisationResult:
    """The optimum per start and the best of them.

    Attributes
    ----------
    model : Model
    vary : tuple of str
        The varied parameters, the columns of ``x`` and ``x0``.
    design, objective, noise : str
        What was minimised, as text (``objective`` e.g. ``"J"``, ``"var:tyre_deflection"``).
    x0, x : ndarray, shape (N, V)
        Each start and the optimum reached from it.
    fun0, fun : ndarray, shape (N,)
        The objective at each start and at its optimum.
    converged : ndarray of bool, shape (N,)
        Whether each start reached a stationary point (a small projected gradient; see the module).
    messages : tuple of str
        Why each start stopped (or why it failed), with its projected gradient.
    iterations : ndarray of int, shape (N,)
        Accepted steps per start.
    evaluations : int
        Batched evaluations of the model (each covers every still-running start), the one at the
        starts included.
    fixed : dict
        The values of the parameters and weights that were not varied.
    bounds : dict
        name -> (low, high).
    active_bounds : tuple of dict, one per start
        {name: "lower" or "upper"} for the parameters whose optimum ended on a
        bound (empty where the optimum is interior).  A converged start with
        an active bound is stationary only within the bounds: its message says
        "optimum on the bound of ..., not an interior optimum".
    constraints : tuple of str
        The constraints, as text (``"rms(absorber_stroke) <= 0.0267"``); empty without.
    constraint_values : ndarray, shape (N, C)
        Each constraint's measure (r.m.s., variance, a_w or probability) at each optimum.
    active_constraints : tuple of tuple of str, one per start
        The constraints on their bound at the optimum (within a relative 1e-6 of the
        variance they bound).  A converged start with one is a constrained optimum:
        its message reads "CONVERGENCE on constraint ...".
    violated_constraints : tuple of tuple of str, one per start
        The constraints not met at the optimum (by more than ``ctol``).
    feasible : ndarray of bool, shape (N,)
        Whether each optimum meets every constraint (to ``ctol``); an infeasible
        start is never converged and its message begins "INFEASIBLE".
    multipliers : ndarray, shape (N, C)
        The Lagrange multipliers of the constraints in their variance form, in
        the objective's unit: F at the optimum falls by about
        multiplier * d(v_max) / v_max when a bound's variance v_max is
        loosened; zero for an inactive constraint.
    """

    model: Model
    vary: tuple
    design: str
    objective: str
    noise: str
    x0: np.ndarray
    x: np.ndarray
    fun0: np.ndarray
    fun: np.ndarray
    converged: np.ndarray
    messages: tuple
    iterations: np.ndarray
    evaluations: int
    fixed: dict
    bounds: dict = field(default_factory=dict)
    active_bounds: tuple = ()
    constraints: tuple = ()
    constraint_values: np.ndarray | None = None
    active_constraints: tuple = ()
    violated_constraints: tuple = ()
    feasible: np.ndarray | None = None
    multipliers: np.ndarray | None = None

    @property
    def best(self) -> int:
        """Index of the start whose optimum has the least objective (NaN ones last, infeasible ones
        after the feasible)."""
        fun = np.where(np.isfinite(self.fun), self.fun, np.inf)
        if self.feasible is not None and self.feasible.any():
            fun = np.where(self.feasible, fun, np.inf)
        return int(np.argmin(fun))

    @property
    def on_bound(self) -> np.ndarray:
        """Whether each optimum lies on a parameter bound or a constraint, shape (N,) of bool."""
        bounds = [bool(a) for a in self.active_bounds] if self.active_bounds else [False] * len(self.fun)
        limits = [bool(a) for a in self.active_constraints] if self.active_constraints else [False] * len(self.fun)
        return np.array([a or b for a, b in zip(bounds, limits)], dtype=bool)

    @property
    def optimum(self) -> dict:
        """The best optimum, {varied name: value}."""
        return dict(zip(self.vary, map(float, self.x[self.best])))

    @property
    def improvement(self) -> np.ndarray:
        """Percent decrease of the objective from each start, 100 (1 - fun / fun0), shape (N,)."""
        return 100 * (1 - self.fun / self.fun0)

    def values(self, start: int | None = None) -> dict:
        """Every parameter and weight at the optimum of ``start`` (the best by default)."""
        i = self.best if start is None else int(start)
        return dict(self.fixed) | dict(zip(self.vary, map(float, self.x[i])))

    def to_dict(self) -> dict:
        """A JSON-ready summary: the best optimum and every start."""
        b = self.best
        return {
            "model": self.model.name, "design": self.design, "objective": self.objective, "noise": self.noise,
            "vary": list(self.vary), "bounds": {k: list(v) for k, v in self.bounds.items()},
            "best": {"start": b, "optimum": self.optimum, "objective": float(self.fun[b]),
                     "objective_at_start": float(self.fun0[b]), "improvement_percent": float(self.improvement[b]),
                     "converged": bool(self.converged[b]), "message": self.messages[b],
                     "active_bounds": dict(self.active_bounds[b]) if self.active_bounds else {},
                     **self._constraint_summary(b)},
            "starts": [{"start": dict(zip(self.vary, map(float, self.x0[i]))),
                        "optimum": dict(zip(self.vary, map(float, self.x[i]))),
                        "objective_at_start": float(self.fun0[i]), "objective": float(self.fun[i]),
                        "converged": bool(self.converged[i]), "message": self.messages[i],
                        "iterations": int(self.iterations[i]), **self._constraint_summary(i)}
                       for i in range(len(self.fun))],
            "evaluations": self.evaluations, "fixed": dict(self.fixed),
        }


    def _constraint_summary(self, i: int) -> dict:
        if not self.constraints:
            return {}
        return {"feasible": bool(self.feasible[i]), "active_constraints": list(self.active_constraints[i]),
                "violated_constraints": list(self.violated_constraints[i]),
                "constraint_values": dict(zip(self.constraints, map(float, self.constraint_values[i])))}


# --------------------------------------------------------------------------- constraints

_MEASURES = ("rms", "var", "aw", "exceed")
_OPERATORS = ("<=",)


@dataclass(frozen=True)
class Constraint:
    """One design limit, ``measure <= bound``, for :func:`optimise`'s ``constraints``.

    Attributes
    ----------
    measure : str
        ``"rms:<output>"`` (r.m.s., the output's unit), ``"var:<output>"``
        (its variance), ``"aw:<output>"`` or ``"aw:<output>:<weighting>"``
        (ISO 2631-1 weighted r.m.s. of an acceleration output, Wk by
        default) or ``"exceed:<output>:<L>"`` (the Gaussian probability
        P(|y| > L) = erfc(L / (sqrt 2 rms)), L > 0 in the output's unit).
    bound : float
        The upper bound: positive; for ``exceed`` a probability in (0, 1).

    Every constraint is a bound on one variance: rms <= b is var <= b^2,
    a_w <= b is a_w^2 <= b^2, and, P being decreasing in L / rms, P <= p is
    rms <= L / (sqrt 2 erfcinv(p)).  The optimiser enforces that variance
    form, v / v_max - 1 <= 0 (relative, free of the units; its gradient is the
    exact variance gradient, the chain rule through rms or erfc being a
    positive factor), and reports the measure itself.
    """

    measure: str
    bound: float

    def __str__(self) -> str:
        kind, _, rest = self.measure.partition(":")
        if kind == "exceed":
            output, _, limit = rest.rpartition(":")
            return f"P(|{output}| > {limit}) <= {self.bound:g}"
        name = {"rms": "rms", "var": "var", "aw": "a_w"}[kind]
        return f"{name}({rest.replace(':', ', ')}) <= {self.bound:g}"


@dataclass(frozen=True)
class _Limit:
    """A checked constraint: the variance it bounds (of ``output``, or weighted by ``weighting``) and v_max."""

    constraint: Constraint
    kind: str
    output: str
    weighting: str | None  # the ISO 2631-1 weighting of an a_w constraint
    limit: float | None  # L of an exceedance constraint
    v_max: float

    def measure(self, v: np.ndarray) -> np.ndarray:
        """The constraint's own measure (rms, variance, a_w or P) of the variance v."""
        from ..measures.limits import exceedance_probability

        v = np.asarray(v, dtype=float)
        if self.kind == "var":
            return v
        if self.kind == "exceed":
            bad = ~np.isfinite(v)
            return np.where(bad, np.nan, exceedance_probability(np.sqrt(np.where(bad, 0.0, np.maximum(v, 0.0))),
                                                                 self.limit))
        return np.sqrt(v)


def _constraint_item(where: str, item) -> Constraint:
    """A Constraint from a Constraint, (measure, "<=", bound) or "measure<=bound"."""
    if isinstance(item, Constraint):
        return item
    if isinstance(item, str):
        measure, op, bound = item.partition("<=")
        if not op:
            raise ValueError(f"{where} must read 'MEASURE<=BOUND' (only upper bounds, '<='); got {item!r}")
        try:
            number = float(bound)
        except ValueError:
            raise ValueError(f"{where}: the bound must be a number; got {bound.strip()!r} in {item!r}") from None
        return Constraint(measure.strip(), number)
    if isinstance(item, tuple) and len(item) == 3:
        measure, op, bound = item
        if not (isinstance(op, str) and op in _OPERATORS):
            raise ValueError(f"{where}: the operator must be '<=' (a constraint is an upper bound; bound "
                             f"-measure for a lower one is not smooth in the variance); got {op!r}")
        return Constraint(measure, bound)
    raise TypeError(f"{where} must be a Constraint(measure, bound), a tuple (measure, '<=', bound) or a string "
                    f"'measure<=bound'; got {item!r:.80}")


def _limit(model: Model, where: str, c: Constraint) -> _Limit:
    """The checked variance form of one constraint (names, units and bound refused by name)."""
    from scipy.special import erfcinv

    if not isinstance(c.measure, str) or c.measure.partition(":")[0] not in _MEASURES:
        raise ValueError(f"{where}: the measure must be 'rms:<output>', 'var:<output>', 'aw:<output>' or "
                         f"'exceed:<output>:<L>'; got {c.measure!r}")
    kind, _, rest = c.measure.partition(":")
    bound = _number(f"{where} (the bound of {c.measure})", c.bound)
    weighting = limit = None
    if kind == "aw":
        output, weighting = _aw_output(model, where, rest)
    elif kind == "exceed":
        output, sep, text = rest.rpartition(":")
        try:
            limit = float(text) if sep else math.nan
        except ValueError:
            limit = math.nan
        if not (math.isfinite(limit) and limit > 0):
            raise ValueError(f"{where}: an exceedance is 'exceed:<output>:<L>' with a positive travel L; got "
                             f"{c.measure!r}")
    else:
        output = rest
    if output not in model.outputs:
        raise ValueError(f"{where}: {output!r} is not an output of {model.name}; its outputs are "
                         f"{', '.join(model.outputs)}")
    if kind == "exceed":
        if not 0 < bound < 1:
            raise ValueError(f"{where}: the bound of {c.measure} is a probability, in (0, 1); got {bound:g}")
        v_max = (limit / (math.sqrt(2.0) * float(erfcinv(bound)))) ** 2
    else:
        if bound <= 0:
            raise ValueError(f"{where}: the bound of {c.measure} must be positive (an r.m.s., variance or a_w "
                             f"is never below 0); got {bound:g}")
        v_max = bound if kind == "var" else bound**2
    return _Limit(Constraint(c.measure, bound), kind, output, weighting, limit, v_max)


def _limits(model: Model, constraints) -> tuple:
    """The checked constraints, a tuple of _Limit (empty for None)."""
    if constraints is None:
        return ()
    if isinstance(constraints, (str, Constraint)) or not isinstance(constraints, Sequence):
        raise TypeError("constraints must be a sequence of constraints (Constraint, (measure, '<=', bound) or "
                        f"'measure<=bound'); got {type(constraints).__name__} {constraints!r:.80}")
    limits = tuple(_limit(model, f"constraints[{i}]", _constraint_item(f"constraints[{i}]", item))
                   for i, item in enumerate(constraints))
    texts = [str(l.constraint) for l in limits]
    twice = sorted({t for t in texts if texts.count(t) > 1})
    if twice:
        raise ValueError(f"constraints: {', '.join(twice)} given more than once")
    return limits


# --------------------------------------------------------------------------- the problem


@dataclass(frozen=True)
class _Problem:
    """Everything an evaluation needs; built and checked once by :func:`_problem`."""

    model: Model
    vary: tuple
    low: np.ndarray  # (V,) bounds in parameter units
    high: np.ndarray
    log: np.ndarray  # (V,) bool: varied as log(theta)
    fixed: dict  # name -> float, every parameter (and weight where needed) not varied
    weights: np.ndarray  # (p,) weight of each output in F (J's from the cost, or the user's)
    noise: np.ndarray  # (m_d + m_u,) or (m_d + m_u, q): the noise input as columns of [B1 B2]
    design: str
    W: float
    texts: tuple  # (objective, noise) as text
    is_J: bool  # the model's J (LQR: the cost's own, stationary in the gain)
    aw: tuple | None = None  # (output, weighting) of an a_w objective
    limits: tuple = ()  # the constraints, _Limit each

    def to_z(self, theta: np.ndarray) -> np.ndarray:
        return np.where(self.log, np.log(np.where(self.log, theta, 1.0)), theta / self.high)

    def to_theta(self, z: np.ndarray) -> np.ndarray:
        """theta of z; a z at a bound is exactly that bound (exp(log(high)) need not be high)."""
        theta = np.where(self.log, np.exp(np.where(self.log, z, 0.0)), z * self.high)
        zlo, zhi = self.to_z(self.low), self.to_z(self.high)
        return np.where(z <= zlo, self.low, np.where(z >= zhi, self.high, theta))

    def z_bounds(self) -> list:
        return list(zip(self.to_z(self.low), self.to_z(self.high)))


def _names(model: Model, vary, design: str = "passive") -> tuple:
    """The varied names: parameters, and for an LQR design also weights of its cost (they move the gain)."""
    if isinstance(vary, str) or not isinstance(vary, Sequence) or not vary:
        raise TypeError(f"vary must be a nonempty list of parameter names of {model.name} "
                        f"({', '.join(model.parameters)}); got {vary!r}")
    names = tuple(vary)
    allowed = model.parameters + (model.weights if design == "lqr" else ())
    for name in names:
        if not isinstance(name, str) or name not in allowed:
            extra = (" (a weight: the optimiser varies parameters, and the weights of an LQR design with "
                     "control='lqr')") if name in model.weights else ""
            raise ValueError(f"vary: {name!r} is not a parameter of {model.name}{extra}; "
                             f"its parameters are {', '.join(model.parameters)}")
    if len(set(names)) != len(names):
        raise ValueError(f"vary names a parameter twice: {list(names)}")
    return names


def _number(where: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise TypeError(f"{where} must be a finite real number; got {value!r}")
    return float(value)


def _kinds(model: Model) -> dict:
    kinds = getattr(model.module, "PARAMETER_KINDS", ("",) * len(model.parameters))
    return dict(zip(model.parameters, kinds))


def _bounds(model: Model, vary: tuple, bounds, given: dict) -> tuple:
    """(low, high, log) arrays of the varied names; default value / 10 .. value * 10."""
    if bounds is None:
        bounds = {}
    if not isinstance(bounds, Mapping):
        raise TypeError(f"bounds must be a mapping {{name: (low, high)}}; got {type(bounds).__name__}")
    unknown = sorted(set(bounds) - set(vary))
    if unknown:
        raise ValueError(f"bounds: {', '.join(map(repr, unknown))} not varied (vary is {', '.join(vary)})")
    kinds = _kinds(model)
    low, high = [], []
    for name in vary:
        if name in bounds:
            pair = bounds[name]
            if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise TypeError(f"bounds[{name!r}] must be a pair (low, high); got {pair!r}")
            lo, hi = (_number(f"bounds[{name!r}]", v) for v in pair)
        elif name in given and given[name] > 0:
            lo, hi = given[name] / _DEFAULT_SPAN, given[name] * _DEFAULT_SPAN
        else:
            raise ValueError(f"bounds: give bounds for {name!r} (or a positive value of it, the start, "
                             f"for the default value/{_DEFAULT_SPAN:g} to value*{_DEFAULT_SPAN:g})")
        positive = kinds.get(name) not in _NONNEGATIVE_KINDS
        if lo < 0 or (positive and lo <= 0):
            need = "positive" if positive else "nonnegative"
            raise ValueError(f"bounds[{name!r}] must be {need} ({name} is a {kinds.get(name) or 'parameter'}); "
                             f"got ({lo:g}, {hi:g})")
        if not hi > lo:
            raise ValueError(f"bounds[{name!r}] must have low < high; got ({lo:g}, {hi:g})")
        low.append(lo)
        high.append(hi)
    low, high = np.array(low), np.array(high)
    return low, high, low > 0


def _weighting_name(where: str, weighting) -> str:
    from ..measures.iso2631 import get_weighting

    try:
        return get_weighting(weighting).name
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def _aw_output(model: Model, where: str, text: str) -> tuple:
    """(output, weighting name) of 'aw:<output>' or 'aw:<output>:<weighting>' (Wk by default), checked:
    an acceleration output of the model (rad/s^2 with We)."""
    from ..measures.iso2631 import _acceleration_row

    output, _, weighting = text.partition(":")
    weighting = _weighting_name(where, weighting or "Wk")
    if output not in model.outputs:
        raise ValueError(f"{where}: {output!r} is not an output of {model.name}; its outputs are "
                         f"{', '.join(model.outputs)}")
    try:
        _acceleration_row(model, output, weighting)
    except ValueError as exc:
        raise ValueError(f"{where}: a_w needs an acceleration output: {exc}") from None
    return output, weighting


def _objective(model: Model, objective, weights: dict, vary: tuple = ()) -> tuple:
    """(weights per output (p,), text, a_w spec or None) of the objective.

    With weights of the cost varied, "J" is the J of the weights as given (the starts'), evaluated on
    the loop of the varied weights: a weighted sum of variances, not the design's own cost."""
    p = len(model.outputs)
    if isinstance(objective, str) and objective == "J":
        missing = [w for w in model.weights if w not in weights]
        if missing:
            raise TypeError(f"objective 'J' needs the weights of {model.name}'s cost: missing "
                            f"{', '.join(map(repr, missing))}")
        w = np.asarray(model.output_weights(**{w: weights[w] for w in model.weights}), dtype=float)
        varied = [v for v in vary if v in model.weights]
        if varied:
            given = ", ".join(f"{k}={weights[k]:g}" for k in model.weights)
            return w, f"J ({given})", None
        return w, "J", None
    if isinstance(objective, str) and objective.startswith("aw:"):
        output, weighting = _aw_output(model, "objective", objective[3:])
        return np.zeros(p), f"a_w({output}, {weighting})", (output, weighting)
    if isinstance(objective, str) and objective.startswith("var:"):
        objective = {objective[4:]: 1.0}
    if not isinstance(objective, Mapping) or not objective:
        raise ValueError(f"objective must be 'J', 'var:<output>', 'aw:<output>' or a mapping {{output: weight}} of "
                         f"{model.name}'s outputs ({', '.join(model.outputs)}); got {objective!r}")
    w = np.zeros(p)
    for name, value in objective.items():
        if name not in model.outputs:
            raise ValueError(f"objective: {name!r} is not an output of {model.name}; its outputs are "
                             f"{', '.join(model.outputs)}")
        value = _number(f"objective[{name!r}]", value)
        if value < 0:
            raise ValueError(f"objective[{name!r}] must be a nonnegative weight; got {value:g}")
        w[model.outputs.index(name)] = value
    if not (w > 0).any():
        raise ValueError("objective: at least one weight must be positive")
    text = " + ".join(f"{v:g} var({k})" if v != 1 else f"var({k})" for k, v in objective.items() if v > 0)
    return w, text, None


def _noise(model: Model, noise, design: str) -> tuple:
    """The noise input as coefficients of the columns of [B1 B2], shape (q_d + m, q), and its text."""
    channels = model.disturbances + model.controls
    if noise is None or (isinstance(noise, str) and noise == "road"):
        if not model.disturbances:
            raise ValueError(f"noise: {model.name} has no road channel; name an actuator ({', '.join(model.controls)})")
        return np.eye(len(channels))[:, :len(model.disturbances)], "road (" + ", ".join(model.disturbances) + ")"
    if isinstance(noise, str):
        noise = {noise: 1.0}
    if not isinstance(noise, Mapping) or not noise:
        raise ValueError(f"noise must be 'road', a channel of {model.name} ({', '.join(channels)}) or a mapping "
                         f"{{channel: coefficient}}; got {noise!r}")
    column = np.zeros((len(channels), 1))
    for name, value in noise.items():
        if name not in channels:
            raise ValueError(f"noise: {name!r} is not an input channel of {model.name}; its road channels are "
                             f"{', '.join(model.disturbances) or 'none'}, its actuators "
                             f"{', '.join(model.controls) or 'none'}")
        column[channels.index(name), 0] = _number(f"noise[{name!r}]", value)
    if not column.any():
        raise ValueError("noise: at least one coefficient must be nonzero")
    if design == "lqr" and column[len(model.disturbances):].any():
        raise ValueError("noise through an actuator (a white force with the loop open) needs design='passive'; "
                         "an LQR design drives its actuators")
    text = " + ".join(f"{v:g} {k}" if v != 1 else k for k, v in noise.items() if v != 0)
    return column, text


def _check_feedthrough(problem_model: Model, weights: np.ndarray, noise: np.ndarray, fixed_params: dict) -> None:
    """An objective output that the noise reaches directly (D) has infinite variance: refuse it."""
    q = len(problem_model.disturbances)
    forces = noise[q:]
    if not forces.any():
        return
    _, D = problem_model.output_matrices(**fixed_params)
    direct = np.abs(np.asarray(D) @ forces).sum(axis=-1) > 0
    bad = [o for o, d, w in zip(problem_model.outputs, direct, weights) if d and w > 0]
    if bad:
        raise ValueError(f"objective: {', '.join(map(repr, bad))} depend(s) directly on the white-noise force "
                         "(its variance is infinite); choose other outputs")


def _problem(model, vary, bounds, objective, noise, design, W, values: dict, constraints=None) -> _Problem:
    model = load_model(model)
    if design not in DESIGNS:
        raise ValueError(f"control must be one of {', '.join(DESIGNS)}; got {design!r}")
    if design == "lqr" and model.m == 0:
        raise ValueError(f"design='lqr': {model.name} has no actuator; use design='passive'")
    W = _number("W", W)
    if W <= 0:
        raise ValueError(f"W (the noise intensity) must be positive; got {W:g}")
    vary = _names(model, vary, design)
    unknown = sorted(set(values) - set(model.parameters) - set(model.weights))
    if unknown:
        raise TypeError(f"{model.name}: unknown parameter or weight {', '.join(map(repr, unknown))}; expected "
                        f"{', '.join(model.parameters + model.weights)}")
    given = {k: _number(k, v) for k, v in values.items()}
    missing = [p for p in model.parameters if p not in vary and p not in given]
    if missing:
        raise TypeError(f"{model.name}: missing parameter {', '.join(map(repr, missing))} (not varied: give its value)")
    weights = {w: given[w] for w in model.weights if w in given}
    if design == "lqr":
        absent = [w for w in model.weights if w not in weights and w not in vary]
        if absent:
            raise TypeError(f"design='lqr' needs the weights of {model.name}'s cost: missing "
                            f"{', '.join(map(repr, absent))}")
    low, high, log = _bounds(model, vary, bounds, given)
    w, objective_text, aw = _objective(model, objective, weights, vary)
    limits = _limits(model, constraints)
    column, noise_text = _noise(model, noise, design)
    if column[len(model.disturbances):].any():
        weighted = ([objective_text] if aw else []) + [str(l.constraint) for l in limits if l.kind == "aw"]
        if weighted:
            raise ValueError(f"a_w ({', '.join(weighted)}) is the ride comfort under the road: it needs noise "
                             "through the road, not through an actuator")

    fixed = {k: v for k, v in given.items() if k not in vary}
    sample = fixed | dict(zip(vary, np.sqrt(low * high) if log.all() else (low + high) / 2))
    # the constrained outputs need a finite variance as much as the objective's
    seen = w + sum((np.eye(len(w))[model.outputs.index(l.output)] for l in limits), np.zeros(len(w)))
    _check_feedthrough(model, seen, column, {p: sample[p] for p in model.parameters})
    return _Problem(model, vary, low, high, log, fixed, w, column, design, W, (objective_text, noise_text),
                    objective_text == "J", aw, limits)


# --------------------------------------------------------------------------- evaluation


def _values(problem: _Problem, theta: np.ndarray) -> dict:
    """Every parameter and weight at the rows of ``theta`` (K, V); weights not given are 0
    (they enter neither a passive design nor a variance)."""
    model = problem.model
    values = {w: 0.0 for w in model.weights} | dict(problem.fixed)
    return values | {name: theta[:, j] for j, name in enumerate(problem.vary)}


def _road_intensity(problem: _Problem):
    """The road intensity of the noise: W on every road, or W c c^T for the combination c of roads."""
    c = problem.noise[:len(problem.model.disturbances)]
    if c.shape[1] > 1:  # every road, the identity
        return problem.W
    return intensity_matrix(problem.W * (c @ c.T))


def _through_actuators(problem: _Problem) -> bool:
    return bool(problem.noise[len(problem.model.disturbances):].any())


def _road_gradient(problem: _Problem, values: dict) -> tuple:
    """F and dF/dtheta (K, V) for noise through the roads: :mod:`.gradient`'s exact gradients."""
    W, rows = _road_intensity(problem), np.flatnonzero(problem.weights)
    if problem.aw is not None:
        value, gradient = _aw_squared(problem, values, *problem.aw)
        aw = np.sqrt(value)
        with np.errstate(divide="ignore", invalid="ignore"):  # d a_w = d(a_w^2) / (2 a_w)
            return aw, gradient / (2 * aw[..., None])
    if problem.is_J:
        g = J_gradient(problem.model, problem.vary, W=W, control=problem.design, errors="nan", **values)
        return g.value, g.gradient
    g = variance_gradient(problem.model, problem.vary, W=W, outputs=[problem.model.outputs[i] for i in rows],
                          control=problem.design, errors="nan", **values)
    w = problem.weights[rows]
    return g.value @ w, g.gradient @ w


def _aw_squared(problem: _Problem, values: dict, output: str, weighting: str) -> tuple:
    """a_w^2 of ``output`` and its gradient dtheta (K, V): :func:`.gradient.weighted_variance_gradient`."""
    g = weighted_variance_gradient(problem.model, problem.vary, W=_road_intensity(problem), output=output,
                                   weighting=weighting, control=problem.design, errors="nan", **values)
    return g.value, g.gradient


def _constraint_gradient(problem: _Problem, values: dict, K: int) -> tuple:
    """The constraints' variances v (K, C) and their gradients dtheta (K, C, V): one batched call for
    every r.m.s., variance and exceedance (their outputs' variances), one per a_w."""
    limits, V = problem.limits, len(problem.vary)
    v, dv = np.empty((K, len(limits))), np.empty((K, len(limits), V))
    plain = sorted({l.output for l in limits if l.kind != "aw"}, key=problem.model.outputs.index)
    if plain and _through_actuators(problem):
        rows = [problem.model.outputs.index(o) for o in plain]
        pairs = [_force_gradient(problem, values, np.eye(len(problem.model.outputs))[r]) for r in rows]
        var = np.stack([np.broadcast_to(a, (K,)) for a, _ in pairs], axis=-1)
        dvar = np.stack([np.broadcast_to(b, (K, V)) for _, b in pairs], axis=-1)
    elif plain:
        g = variance_gradient(problem.model, problem.vary, W=_road_intensity(problem), outputs=plain,
                              control=problem.design, errors="nan", **values)
        var, dvar = np.broadcast_to(g.value, (K, len(plain))), np.broadcast_to(g.gradient, (K, V, len(plain)))
    for j, l in enumerate(limits):
        if l.kind == "aw":
            value, gradient = _aw_squared(problem, values, l.output, l.weighting)
            v[:, j], dv[:, j] = value, gradient
        else:
            k = plain.index(l.output)
            v[:, j], dv[:, j] = var[:, k], dvar[:, :, k]
    return v, dv


def _force_gradient(problem: _Problem, values: dict, weights: np.ndarray | None = None) -> tuple:
    """F (or sum_i weights_i var(y_i)) and its gradient dtheta for noise through actuators (a passive design):
    :func:`.gradient.h2_cost_gradient` with the loop's noise input B = [B1 B2] c (one adjoint)."""
    model, c = problem.model, problem.noise
    params = {p: values[p] for p in model.parameters}
    A, B1, B2 = model.state_space(**params)
    dA, dB1, dB2 = model.state_space_derivatives(problem.vary, **params)
    C, _ = model.output_matrices(**params)
    dC, _ = model.output_derivatives(problem.vary, **params)
    # The generated functions return every matrix at the full batch shape, so they concatenate as they are.
    B = np.concatenate([B1, B2], axis=-1) @ c
    dB = np.concatenate([dB1, dB2], axis=-1) @ c
    g = h2_cost_gradient(A, B, C, problem.weights if weights is None else weights, dA, dB, dC, problem.W,
                         errors="nan")
    return g.value, g.gradient


def _objective_gradient(problem: _Problem, theta: np.ndarray) -> tuple:
    """F and its gradient dF/dtheta at each row of ``theta`` (K, V), NaN where the design fails;
    one batched call."""
    values = _values(problem, theta)
    with _quiet_members():
        F, dF = (_force_gradient if _through_actuators(problem) else _road_gradient)(problem, values)
    return np.broadcast_to(F, theta.shape[:1]), np.broadcast_to(dF, theta.shape)


def _evaluate_theta(problem: _Problem, theta: np.ndarray) -> tuple:
    """F and its gradient in the optimiser's coordinates z at each row of ``theta`` (K, V):
    dF/dz = dF/dtheta dtheta/dz, dtheta/dz = theta (log) or the upper bound (linear)."""
    F, dF = _objective_gradient(problem, theta)
    return F, dF * np.where(problem.log, theta, problem.high)


def _evaluate(problem: _Problem, Z: np.ndarray) -> tuple:
    """F and its gradient in the optimiser's coordinates z at each row of Z (K, V)."""
    return _evaluate_theta(problem, problem.to_theta(Z))


def _constraints_theta(problem: _Problem, theta: np.ndarray) -> tuple:
    """The constraints' variances v (K, C) and their gradients in z (K, C, V) at the rows of ``theta``."""
    with _quiet_members():
        v, dv = _constraint_gradient(problem, _values(problem, theta), theta.shape[0])
    return v, dv * np.where(problem.log, theta, problem.high)[:, None, :]


# --------------------------------------------------------------------------- the driver: projected BFGS across starts


def _active_bounds(vary: tuple, z: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> dict:
    """{name: "lower" / "upper"} where the optimiser's coordinate z sits on a bound (the projection puts it there
    exactly; a relative 1e-12 of the span allows for the round trip through parameter units)."""
    tol = 1e-12 * (hi - lo)
    return {name: side for name, zj, l, h, t in zip(vary, z, lo, hi, tol)
            for side, on in (("lower", zj <= l + t), ("upper", zj >= h - t)) if on}


def _bound_note(active: dict) -> str:
    """The message's note on active bounds ("" for an interior optimum)."""
    if not active:
        return ""
    which = ", ".join(f"the {side} bound of {name}" for name, side in active.items())
    return f"; optimum on {which}, not an interior optimum (widen bounds to look beyond it)"


# --------------------------------------------------------------------------- starts


def _design_bytes(problem: _Problem) -> int:
    """The working memory of one design in a batched evaluation, an upper estimate (see _BYTES_PER_DESIGN)."""
    size = problem.model.n + len(problem.model.outputs)
    return _BYTES_PER_DESIGN * size**2 * (8 * len(problem.vary) + 24)


def _max_starts(problem: _Problem) -> int:
    """The most starts whose one batched evaluation fits _MEMORY_BUDGET."""
    return max(1, _MEMORY_BUDGET // _design_bytes(problem))


def _check_batch(problem: _Problem, N: int) -> None:
    """Refuse more starts than one batched evaluation can hold in memory (before drawing any)."""
    limit = _max_starts(problem)
    if N > limit:
        need = N * _design_bytes(problem) / 2**30
        raise ValueError(f"starts: {N} starts are more than the {limit} that one batched evaluation of "
                         f"{problem.model.name} varying {len(problem.vary)} parameters holds in "
                         f"{_MEMORY_BUDGET / 2**30:g} GiB (about {need:.3g} GiB needed); give at most {limit} "
                         "starts, or chunk_size= to run them in groups")


def _starts(problem: _Problem, starts, given: dict, seed, batch: int | None = None) -> np.ndarray:
    """The starting points (N, V) in parameter units, each inside the bounds; ``batch``: the most of
    them evaluated at once (all by default), which must fit the memory budget."""
    vary = problem.vary
    first = np.array([[given[n] for n in vary]]) if all(n in given for n in vary) else np.empty((0, len(vary)))
    if starts is None:
        if not first.size:
            absent = [n for n in vary if n not in given]
            raise ValueError(f"starts: give the start of {', '.join(map(repr, absent))} as a value, or starts=N "
                             "(N points spread within the bounds)")
        X0 = first
    elif isinstance(starts, numbers.Integral) and not isinstance(starts, bool):
        if starts < 1:
            raise ValueError(f"starts must be a positive number of starting points; got {starts}")
        _check_batch(problem, min(int(starts), batch or int(starts)))
        rng = np.random.default_rng(seed)
        u = rng.random((int(starts) - first.shape[0], len(vary)))
        zlo, zhi = np.array(problem.z_bounds()).T
        X0 = np.concatenate([first, problem.to_theta(zlo + u * (zhi - zlo))])
    else:
        try:
            X0 = np.array(starts, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"starts must be None, a number of starts or an array (N, {len(vary)}); "
                            f"got {type(starts).__name__}") from None
        if X0.ndim == 1 and len(vary) == 1:
            X0 = X0[:, None]
        if X0.ndim != 2 or X0.shape[1] != len(vary) or X0.shape[0] == 0 or not np.isfinite(X0).all():
            raise ValueError(f"starts must be finite, of shape (N, {len(vary)}) (one column per varied name "
                             f"{', '.join(vary)}); got shape {X0.shape}")
        _check_batch(problem, min(X0.shape[0], batch or X0.shape[0]))
    outside = (X0 < problem.low) | (X0 > problem.high)
    if outside.any():
        i, j = np.argwhere(outside)[0]
        raise ValueError(f"starts: {vary[j]} = {X0[i, j]:g} (start {i}) is outside its bounds "
                         f"({problem.low[j]:g}, {problem.high[j]:g})")
    return X0


def _control_of(control, design) -> str:
    """``control``, or its deprecated name ``design`` (with a warning); "passive" by default."""
    from ..loop.closed_loop import _control_or_old

    return _control_or_old("optimise", control, "design", design)


def optimise(model, vary: Sequence, bounds: Mapping | None = None, objective="J", *, noise=None,
             control: str | None = None, design: str | None = None, starts=None, W: float = 1.0,
             seed: int | None = 0, gtol: float = 1e-10, ftol: float = 1e-15, maxiter: int = 500,
             constraints: Sequence | None = None, ctol: float = 1e-9, chunk_size: int | None = None,
             client=None, progress=None, **fixed) -> OptimisationResult:
    """Minimise an H2 objective over some parameters of a model, from one or many starts at once.

    Parameters
    ----------
    model : str, path or Model
        A shipped model or a generated user model.
    vary : sequence of str
        The parameters to vary; with ``control="lqr"`` also weights of the
        cost (they move the gain; positive, varied as their logarithm).
    bounds : mapping, optional
        name -> (low, high) in the parameter's units; positive for masses and
        stiffnesses, ``low`` may be 0 for a damping.  By default a varied
        name given a positive value (its start) varies from value / 10 to
        value * 10.
    objective : "J", "var:<output>", "aw:<output>" or mapping
        The model's J (eq. 12: its cost weights, which must then be given),
        the variance of one output, the ISO 2631-1 weighted r.m.s. a_w of an
        acceleration output (``"aw:<output>:<weighting>"`` for another
        weighting than Wk; noise through the road), or ``{output: weight}``
        for sum_i w_i var(y_i); see the module docstring.  With weights
        varied (``control="lqr"``), "J" is the J of the weights as given,
        on the loop of the varied weights.
    noise : None, "road", str or mapping
        The white-noise input: every road channel (default), one channel
        (a disturbance or, with ``design="passive"``, an actuator used as a
        white force), or ``{channel: coefficient}``.
    control : {"passive", "lqr"}
        u = 0 (the default), or the LQR design of the model's cost at every step.
    design : str, optional
        Deprecated name of ``control`` (warns).
    starts : None, int or array_like (N, V)
        None: the given values of the varied names; N: those (if given) and
        points drawn (``seed``) log-uniformly (uniformly for bounds from 0)
        within the bounds; an array: the starts themselves.  Every start must
        lie within the bounds.
    W : float
        Intensity of the white noise (two-sided; m^2/s for road velocity,
        N^2 s for a force); the optimum does not depend on it.
    seed : int or None
        Seed of the drawn starts (nonnegative; None: unseeded).
    gtol, ftol, maxiter : float, float, int
        The driver's tolerances, on F / F(start) in the optimiser's
        coordinates: a start has converged where its projected gradient
        max_i |P(z - g)_i - z_i| is at most ``gtol`` (P the projection on
        the bounds, as L-BFGS-B's pgtol), or where a step that decreases F
        measurably (by more than its rounding) decreases it by at most
        ``ftol`` max(|F|, F(start)) and that projected gradient is at most
        1e-5 (with the default ftol, below F's rounding, only gtol stops a
        start: the exact gradients carry it on where F no longer changes);
        ``maxiter`` limits the accepted steps of each start (a start stopped
        by it is not converged).
    constraints : sequence, optional
        Upper bounds on measures, all met at once: each a :class:`Constraint`,
        a tuple ``(measure, "<=", bound)`` or a string ``"measure<=bound"``,
        the measure ``"rms:<output>"``, ``"var:<output>"``, ``"aw:<output>"``
        or ``"exceed:<output>:<L>"`` (P(|y| > L) of a Gaussian y), e.g.
        ``[("rms:absorber_stroke", "<=", 0.08 / 3), "aw:sprung_acceleration<=0.5"]``.
        Solved by an augmented Lagrangian around the projected BFGS, every
        start with its own multipliers and penalty (:mod:`avabsorber.numerics.augmented`),
        with the exact gradients of every constraint.
    ctol : float
        With constraints: the relative violation v / v_max - 1 allowed at a
        converged optimum (and its complementarity, max |min(-c, lambda / mu)|).
    chunk_size : int, optional
        Optimise the starts in groups of this many, one batched run each (by
        default all in one; each group must fit the memory budget, not all
        of them).  The starts are drawn first, so the groups share them; a
        start's result depends on the size of its group only by rounding
        (the batched solvers take other paths for small batches).
        ``evaluations`` is then the sum over the groups.
    client : dask.distributed.Client, optional
        Run the groups (``chunk_size``; by default one per worker thread of
        the cluster) on this cluster, as :func:`~avabsorber.vehicle.sweep.sweep`
        does its chunks: each task is sent the problem's definition and its
        starts, never arrays of designs.  The result equals that of the same
        ``chunk_size`` without a client, bit for bit.
    progress : None, bool or callable(done, total)
        A progress bar of the starts that have stopped: None (default) at a
        terminal or in a notebook once the run has taken a second, nothing
        otherwise; True or False force it on or off; a callable is called
        with (starts stopped, starts) instead.
    **fixed
        Every parameter not varied (and the weights for ``"J"`` or
        ``design="lqr"``); a varied name's value is its start.

    Returns
    -------
    OptimisationResult
        With constraints, per start also the constraints' values, the active
        ones and whether it is feasible: an optimum on a constraint or a bound
        says so in its message, an infeasible start is reported infeasible.

    Raises
    ------
    ValueError, TypeError
        Unknown or missing names, bounds that are empty, not positive for a
        positive parameter or do not contain a start, an unknown objective,
        design or noise channel, an objective output the noise reaches
        directly, a design that fails at every start, more starts than one
        batched evaluation holds in memory (``_MEMORY_BUDGET``, 1 GiB: about
        19 000 starts of the paper's absorber varying three parameters).
    """
    design = _control_of(control, design)
    problem = _problem(model, vary, bounds, objective, noise, design, W, fixed, constraints)
    for name, value in (("gtol", gtol), ("ftol", ftol), ("ctol", ctol)):
        if _number(name, value) <= 0:
            raise ValueError(f"{name} must be positive; got {value!r}")
    if isinstance(maxiter, bool) or not isinstance(maxiter, numbers.Integral) or maxiter < 1:
        raise ValueError(f"maxiter must be a positive integer; got {maxiter!r}")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0):
        error = ValueError if isinstance(seed, numbers.Integral) and not isinstance(seed, bool) else TypeError
        raise error(f"seed must be a nonnegative integer or None; got {seed!r}")
    chunk = None if chunk_size is None else _count("chunk_size", chunk_size)
    _check_client(client)
    _check_progress(progress)
    given = {k: float(v) for k, v in fixed.items()}
    if client is not None and chunk is None:
        chunk = _client_chunk(client, starts)
    X0 = _starts(problem, starts, given, seed, batch=chunk)
    N = X0.shape[0]
    chunk = N if chunk is None else min(chunk, N)
    groups = [(s0, min(N, s0 + chunk)) for s0 in range(0, N, chunk)]
    tolerances = (float(gtol), float(ftol), int(maxiter), float(ctol))
    with _progress(progress, N, "optimise", "start") as bar:
        if client is None:
            parts = []
            for s0, s1 in groups:
                parts.append(_run_starts(problem, X0[s0:s1], *tolerances,
                                         report=lambda done, s0=s0: bar.to(s0 + done)))
        else:
            definition = (problem.model.source, tuple(problem.vary), bounds, objective, noise, design, W,
                          dict(fixed), constraints)
            n = len(groups)
            futures = client.map(_run_definition, [definition] * n, [X0[s0:s1] for s0, s1 in groups],
                                 [tolerances] * n, pure=False)
            parts = []
            for fut, (s0, s1) in zip(futures, groups):
                parts.append(fut.result())
                bar.to(s1)
    if not any(p["any_ok"] for p in parts):
        raise ValueError(f"the objective is not finite and positive at any start (the {design} design fails: "
                         "an undamped mode, or no output that the noise reaches)")
    return _merged(problem, parts)


def _client_chunk(client, starts) -> int:
    """Starts per group on a client: the starts (None, a count or an array) spread evenly over the
    cluster's worker threads."""
    if starts is None:
        return 1
    if isinstance(starts, numbers.Integral) and not isinstance(starts, bool):
        count = max(1, int(starts))
    else:
        count = max(1, int(np.shape(starts)[0]) if np.ndim(starts) else 1)
    try:
        threads = max(1, sum(client.nthreads().values()))
    except Exception:  # a client without a scheduler's thread counts: one group
        threads = 1
    return -(-count // threads)


def _run_definition(definition: tuple, X0: np.ndarray, tolerances: tuple) -> dict:
    """:func:`_run_starts` where it runs (a worker): the problem made again from its picklable definition."""
    model_ref, vary, bounds, objective, noise, design, W, fixed, constraints = definition
    problem = _problem(model_ref, vary, bounds, objective, noise, design, W, fixed, constraints)
    return _run_starts(problem, X0, *tolerances)


def _run_starts(problem: _Problem, X0: np.ndarray, gtol: float, ftol: float, maxiter: int, ctol: float,
                report=None) -> dict:
    """Optimise the starts X0 in one batched run: the per-start fields of :class:`OptimisationResult`
    (and ``any_ok``: some start's design works); ``report(stopped)`` is told of the starts that stopped."""
    report = report or (lambda done: None)
    N = X0.shape[0]
    F0, G0 = _evaluate_theta(problem, X0)  # at X0 itself: fun0 is F at the start as given
    ok = np.isfinite(F0) & (F0 > 0) & np.isfinite(G0).all(axis=-1)
    idx = np.flatnonzero(ok)
    failed = N - idx.size
    if not idx.size:  # a group of them only (optimise refuses a problem where every start fails)
        report(N)
        C = len(problem.limits)
        constrained = dict(constraints=tuple(str(l.constraint) for l in problem.limits),
                           constraint_values=np.full((N, C), np.nan), active_constraints=((),) * N,
                           violated_constraints=((),) * N, feasible=np.zeros(N, dtype=bool),
                           multipliers=np.full((N, C), np.nan)) if C else {}
        return _fields(X0, F0, problem.to_theta(problem.to_z(X0)), np.full(N, np.nan), np.zeros(N, dtype=bool),
                       ["the design fails at this start (not finite)"] * N, np.zeros(N, dtype=int), 1,
                       [{} for _ in range(N)], any_ok=False, **constrained)
    scale = F0[idx]
    lo, hi = (np.array(b) for b in zip(*problem.z_bounds()))
    if problem.limits:
        return _optimise_constrained(problem, X0, F0, idx, lo, hi, gtol, ftol, maxiter, ctol,
                                     lambda done: report(failed + done))

    def evaluate(i, Z):
        F, G = _evaluate(problem, Z)
        return F / scale[i], G / scale[i, None]

    z, f, g, iterations, stop, calls = _minimise(evaluate, problem.to_z(X0[idx]), G0[idx] / scale[:, None], lo, hi,
                                                 gtol, ftol, maxiter, report=lambda done: report(failed + done))
    report(N)
    X, F = problem.to_theta(problem.to_z(X0)), np.full(N, np.nan)
    X[idx], F[idx] = problem.to_theta(z), f * scale
    converged, nit = np.zeros(N, dtype=bool), np.zeros(N, dtype=int)
    messages = ["the design fails at this start (not finite)"] * N
    converged[idx], verdicts = _verdicts(stop, _projected_gradient(z, g, lo, hi), maxiter)
    nit[idx] = iterations
    active = [{} for _ in range(N)]
    for k, i in enumerate(idx):
        active[i] = _active_bounds(problem.vary, z[k], lo, hi)
        messages[i] = verdicts[k] + _bound_note(active[i])
    return _fields(X0, F0, X, F, converged, messages, nit, calls + 1, active)


def _fields(X0, F0, X, F, converged, messages, nit, evaluations, active, any_ok: bool = True, **constrained) -> dict:
    """The per-start fields of one batched run (picklable: no model), to be merged by :func:`_merged`."""
    return dict(x0=X0, fun0=F0, x=X, fun=F, converged=converged, messages=tuple(messages), iterations=nit,
                evaluations=evaluations, active_bounds=tuple(active), any_ok=any_ok, **constrained)


_PER_START = ("x0", "fun0", "x", "fun", "converged", "iterations", "constraint_values", "feasible", "multipliers")
_PER_START_TUPLES = ("messages", "active_bounds", "active_constraints", "violated_constraints")


def _merged(problem: _Problem, parts: list) -> OptimisationResult:
    """One :class:`OptimisationResult` of the groups' fields, in the order of their starts."""
    first = parts[0]
    out = {"evaluations": sum(p["evaluations"] for p in parts)}
    for key in _PER_START:
        if key in first:
            out[key] = np.concatenate([p[key] for p in parts]) if first[key] is not None else None
    for key in _PER_START_TUPLES:
        if key in first:
            out[key] = sum((tuple(p[key]) for p in parts), ())
    if "constraints" in first:
        out["constraints"] = first["constraints"]
    return OptimisationResult(
        model=problem.model, vary=problem.vary, design=problem.design, objective=problem.texts[0],
        noise=problem.texts[1], fixed=dict(problem.fixed),
        bounds={n: (float(lo), float(hi)) for n, lo, hi in zip(problem.vary, problem.low, problem.high)}, **out)


# Within this relative distance of the variance it bounds a constraint is on its bound (active).
_ACTIVE_CONSTRAINT = 1e-6


def _optimise_constrained(problem: _Problem, X0, F0, idx, lo, hi, gtol, ftol, maxiter, ctol, report=None) -> dict:
    """The constrained optimum from the starts ``idx`` (those where the design works): the augmented
    Lagrangian of :mod:`avabsorber.numerics.augmented` on F / F(start) and v / v_max - 1."""
    N, limits = X0.shape[0], problem.limits
    v_max = np.array([l.v_max for l in limits])
    scale = F0[idx]

    def evaluate(i, Z):
        theta = problem.to_theta(Z)
        F, G = _evaluate_theta(problem, theta)
        v, dv = _constraints_theta(problem, theta)
        return F / scale[i], G / scale[i, None], v / v_max - 1, dv / v_max[:, None]

    out = _minimise_constrained(evaluate, problem.to_z(X0[idx]), lo, hi, gtol, ftol, maxiter, ctol, report)
    X, F = problem.to_theta(problem.to_z(X0)), np.full(N, np.nan)
    X[idx], F[idx] = problem.to_theta(out["z"]), out["f"] * scale
    C = len(limits)
    values, multipliers = np.full((N, C), np.nan), np.full((N, C), np.nan)
    converged, feasible, nit = np.zeros(N, dtype=bool), np.zeros(N, dtype=bool), np.zeros(N, dtype=int)
    messages = ["the design fails at this start (not finite)"] * N
    active, on, off = [{} for _ in range(N)], [() for _ in range(N)], [() for _ in range(N)]
    texts = tuple(str(l.constraint) for l in limits)
    for k, i in enumerate(idx):
        c = out["c"][k]
        v = (c + 1) * v_max
        values[i] = [l.measure(vj) for l, vj in zip(limits, v)]
        multipliers[i] = out["multipliers"][k] * scale[k]  # of F itself, not of F / F(start)
        feasible[i] = bool(np.all(c <= ctol))
        converged[i] = bool(out["converged"][k])
        nit[i] = out["iterations"][k]
        active[i] = _active_bounds(problem.vary, out["z"][k], lo, hi)
        on[i] = tuple(t for t, cj in zip(texts, c) if -_ACTIVE_CONSTRAINT <= cj <= ctol)
        off[i] = tuple(t for t, cj in zip(texts, c) if not cj <= ctol)
        messages[i] = _constrained_verdict(out["messages"][k], converged[i], bool(out["infeasible"][k]), texts,
                                           c, values[i], on[i]) + _bound_note(active[i])
    if report is not None:
        report(len(idx))
    return _fields(X0, F0, X, F, converged, messages, nit, out["calls"], active, constraints=texts,
                   constraint_values=values, active_constraints=tuple(on), violated_constraints=tuple(off),
                   feasible=feasible, multipliers=multipliers)


def _constrained_verdict(inner: str, converged: bool, infeasible: bool, texts: tuple, c: np.ndarray,
                         values: np.ndarray, on: tuple) -> str:
    """The message of one constrained start: infeasible, converged on its active constraints or inside
    them, or stopped (the inner method's verdict, about the augmented Lagrangian)."""
    _, _, detail = inner.partition(": ")
    detail = detail.replace("F / F(start)", "the augmented Lagrangian")  # what the inner method minimised
    if infeasible or not np.isfinite(c).all():
        worst = int(np.nanargmax(np.where(np.isfinite(c), c, np.inf)))
        return (f"INFEASIBLE: {texts[worst]} is not met (its measure is {values[worst]:.6g}, the variance it "
                f"bounds {100 * c[worst]:.3g} % above its bound) at the best point found: the penalty method "
                "could not meet it within the bounds")
    if converged and on:
        return f"CONVERGENCE on constraint {' and '.join(on)}: {detail}"
    if converged:
        return f"CONVERGENCE: {detail}; no constraint active"
    if inner.startswith("CONVERGENCE"):
        return f"STOP: the multipliers of the constraints did not settle (feasible to {max(c.max(), 0):.1e}); {detail}"
    return inner
