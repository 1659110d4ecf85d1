"""Budget design: the LQR weights whose design keeps travel (and force) within a stated k-sigma budget.

A ride engineer states the budget as a peak, e.g. "3 sigma absorber travel
<= 8 cm": under a Gaussian stationary response the peak exceeded 0.27 % of the
time is 3 rms, so the budget is rms <= peak / sigma.  :func:`budget_design`
varies the weights of the model's LQR cost (the gain moves with them) and
minimises, subject to every budget at once (:func:`~.optimisation.optimise`
with ``constraints``, exact gradients, an augmented Lagrangian),

- ``objective="J"``: the J of the weights as given, evaluated on the loop of
  the varied weights.  The LQR of the given weights minimises that J over
  every stabilising gain, so without a budget the answer is the given
  weights themselves, and what the budget costs is the rise of J above the
  LQR's, the least possible for any gain of the family;
- ``objective="aw"``: the ISO 2631-1 a_w of the comfort output.

It returns the :class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop` of the
chosen weights and what the budget costs in J and a_w against the LQR of the
given weights.  Power is not budgeted here: the mean actuator power is not a
variance, so it is not one of the optimiser's smooth constraints.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..models.model import load_model
from ..roads.road import _given_intensity
from .optimisation import Constraint, OptimisationResult, optimise

__all__ = ["BudgetDesign", "budget_design"]

# Default bounds of a varied weight: its value / 10^3 .. value * 10^6 (the budget usually asks for more
# penalty on force or travel than the given weights, seldom for less).
_BELOW, _ABOVE = 1e3, 1e6


@dataclass(frozen=True)
class BudgetDesign:
    """The design that meets a budget and what it costs.

    Attributes
    ----------
    loop : ClosedLoop
        The LQR design of the chosen weights.
    unconstrained : ClosedLoop
        The LQR design of the weights as given.
    weights : dict
        The chosen weights (every weight of the cost).
    budget : dict
        {output: peak}, the peaks at ``sigma`` r.m.s.
    sigma : float
    rms, rms_unconstrained : dict
        {output: r.m.s.} of the budgeted outputs, chosen and unconstrained.
    J, J_unconstrained : float
        J of the given weights on each loop (eq. 12 under the road's W).
    aw, aw_unconstrained : float
        ISO 2631-1 a_w of the comfort output [m/s^2] of each loop.
    active : tuple of str
        The budgets the chosen design sits on (their constraints' text).
    result : OptimisationResult
        The optimiser's full result.
    """

    loop: object
    unconstrained: object
    weights: dict
    budget: dict
    sigma: float
    rms: dict
    rms_unconstrained: dict
    J: float
    J_unconstrained: float
    aw: float
    aw_unconstrained: float
    active: tuple
    result: OptimisationResult

    @property
    def J_cost(self) -> float:
        """Percent rise of J above the unconstrained LQR's, 100 (J / J_unconstrained - 1)."""
        return 100 * (self.J / self.J_unconstrained - 1)

    @property
    def aw_cost(self) -> float:
        """Percent rise of a_w above the unconstrained LQR's (negative: the budget also improved comfort)."""
        return 100 * (self.aw / self.aw_unconstrained - 1)

    def to_dict(self) -> dict:
        """A JSON-ready summary."""
        return {"budget": dict(self.budget), "sigma": self.sigma, "weights": dict(self.weights),
                "rms": dict(self.rms), "rms_unconstrained": dict(self.rms_unconstrained), "J": self.J,
                "J_unconstrained": self.J_unconstrained, "J_cost_percent": self.J_cost, "aw": self.aw,
                "aw_unconstrained": self.aw_unconstrained, "aw_cost_percent": self.aw_cost,
                "active": list(self.active), "message": self.result.messages[self.result.best]}


def _budget(model, budget) -> dict:
    if not isinstance(budget, Mapping) or not budget:
        raise TypeError(f"budget must be a non-empty mapping {{output: peak}} of {model.name}'s outputs "
                        f"({', '.join(model.outputs)}); got {budget!r:.80}")
    out = {}
    for name, peak in budget.items():
        if name not in model.outputs:
            raise ValueError(f"budget: {name!r} is not an output of {model.name}; its outputs are "
                             f"{', '.join(model.outputs)}")
        if isinstance(peak, bool) or not isinstance(peak, numbers.Real) or not math.isfinite(peak) or peak <= 0:
            raise ValueError(f"budget[{name!r}] must be a positive peak (in the output's unit); got {peak!r}")
        out[name] = float(peak)
    return out


def _vary(model, vary) -> tuple:
    if vary is None:
        return tuple(model.weights)
    if isinstance(vary, str) or not isinstance(vary, Sequence) or not vary:
        raise TypeError(f"vary must be a non-empty sequence of weights of {model.name} "
                        f"({', '.join(model.weights)}); got {vary!r}")
    bad = [v for v in vary if v not in model.weights]
    if bad:
        raise ValueError(f"vary: {', '.join(map(repr, bad))} not a weight of {model.name}'s cost "
                         f"({', '.join(model.weights)}); a budget design chooses weights")
    return tuple(vary)


def _J_of(loop, W, weights: np.ndarray) -> float:
    """J of the given output weights on ``loop``: sum_i w_i rms_i^2."""
    r = loop.rms(W)
    return float(sum(w * r[o] ** 2 for o, w in zip(loop.model.outputs, weights)))


def budget_design(model, budget: Mapping, *, sigma: float = 3.0, vary: Sequence | None = None,
                  objective: str = "J", output: str | None = None, bounds: Mapping | None = None, W=None,
                  road=None, V=None, starts=None, **values) -> BudgetDesign:
    """The LQR weights whose design meets ``budget`` (sigma r.m.s. <= peak) at the least J or a_w.

    Parameters
    ----------
    model : str, path or Model
        A model with actuators (an LQR design).
    budget : mapping
        {output: peak}: ``sigma`` times the output's r.m.s. must not exceed
        the peak (e.g. ``{"absorber_stroke": 0.08}``, also a force [N]).
    sigma : float
        The peak in r.m.s. (3: exceeded 0.27 % of the time by a Gaussian response).
    vary : sequence of str, optional
        The weights to choose (default every weight of the cost).
    objective : {"J", "aw"}
        J of the given weights (module docstring), or the a_w of ``output``.
    output : str, optional
        The acceleration whose a_w is reported (and minimised with
        ``objective="aw"``); the model's comfort output by default.
    bounds : mapping, optional
        {weight: (low, high)}; by default value / 1e3 .. value * 1e6.
    W, road, V
        The road: its intensity W [m^2/s], or ``road=("iso", "C"), V=25.0``.
    starts : None, int or array_like
        As :func:`~.optimisation.optimise` takes them (default: the given weights).
    **values
        Every parameter and weight of the model (the weights are the start and define J).

    Returns
    -------
    BudgetDesign

    Raises
    ------
    ValueError, TypeError
        A bad budget, sigma, vary, objective or road; a budget that cannot be met within the
        bounds (infeasible), or a search that did not converge (its message).
    """
    from ..designs.design import design
    from ..measures.iso2631 import _default_acceleration, weighted_rms

    where = "budget_design"
    model = load_model(model)
    if not model.m:
        raise ValueError(f"{where}: {model.name} has no actuator; a budget design chooses LQR weights")
    budget = _budget(model, budget)
    if isinstance(sigma, bool) or not isinstance(sigma, numbers.Real) or not math.isfinite(sigma) or sigma <= 0:
        raise ValueError(f"sigma must be a positive number of r.m.s. (3 for a 3 sigma peak); got {sigma!r}")
    vary = _vary(model, vary)
    if objective not in ("J", "aw"):
        raise ValueError(f"objective must be 'J' (the J of the given weights) or 'aw'; got {objective!r}")
    W = _given_intensity(W, road, V, where)
    output = _default_acceleration(model) if output is None else output
    missing = [w for w in model.weights if w not in values]
    if missing:
        raise TypeError(f"{where}: give the weights of {model.name}'s cost (the start and J's): missing "
                        f"{', '.join(map(repr, missing))}")
    if bounds is None:
        zero = [w for w in vary if not values[w] > 0]
        if zero:
            raise ValueError(f"bounds: give bounds for {', '.join(map(repr, zero))} (its value is not positive, so "
                             "there is no default value / 1e3 .. value * 1e6)")
        bounds = {w: (values[w] / _BELOW, values[w] * _ABOVE) for w in vary}
    constraints = [Constraint(f"rms:{name}", peak / float(sigma)) for name, peak in budget.items()]
    result = optimise(model, list(vary), bounds, "J" if objective == "J" else f"aw:{output}", control="lqr",
                      W=W, starts=starts, constraints=constraints, **values)
    b = result.best
    if not result.feasible[b]:
        raise ValueError(f"{where}: the budget {budget} at {sigma:g} sigma cannot be met by the weights "
                         f"{', '.join(vary)} within their bounds: {result.messages[b]}")
    if not result.converged[b]:
        raise ValueError(f"{where}: the search did not converge: {result.messages[b]}")
    chosen = {w: values[w] for w in model.weights} | {w: result.optimum[w] for w in vary if w in result.optimum}
    loop = design(model, "lqr", **(values | chosen))
    free = design(model, "lqr", **values)
    weights = np.asarray(model.output_weights(**{w: values[w] for w in model.weights}), dtype=float)
    r, r0 = loop.rms(W), free.rms(W)
    return BudgetDesign(
        loop=loop, unconstrained=free, weights=chosen, budget=budget, sigma=float(sigma),
        rms={o: float(r[o]) for o in budget}, rms_unconstrained={o: float(r0[o]) for o in budget},
        J=_J_of(loop, W, weights), J_unconstrained=_J_of(free, W, weights),
        aw=float(weighted_rms(loop, W, output)), aw_unconstrained=float(weighted_rms(free, W, output)),
        active=result.active_constraints[b], result=result)
