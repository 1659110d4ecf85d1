"""A model at given parameters, with the output weights of its cost: what every design starts from.

The cost of eq. (12) weighs the named outputs, J = E[y^T diag(w) y] with
y = C x + D u, so its matrices (eq. 14) are

    Q = C^T diag(w) C,   N = C^T diag(w) D,   R = D^T diag(w) D.

A generated model carries them symbolically (checked against the paper's
eq. 14 by ``avabsorber derive``), as functions of its weight parameters
(rho1, rho2, rho3).  A design may also change or add the weight of any output
by name (``weights={"absorber_stroke": 1e4}``) without re-deriving: Q, N and R
are then formed numerically from C, D and the weights, by the formula above.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ...numerics._checks import _array
from .model import Model, load_model

__all__ = ["Plant", "plant"]


@dataclass(frozen=True)
class Plant:
    """x' = A x + B1 d + B2 u, y = C x + D u of a model at its parameters, and the cost's weights.

    Attributes
    ----------
    model : Model
    params : dict
        The parameters as given.
    A, B1, B2, C, D : ndarray
        Shapes (*S, n, n), (*S, n, r), (*S, n, m), (*S, p, n), (*S, p, m).
    w : ndarray of shape (*S, p), or None
        The weight of each output in J; None when no weight was given.
    symbolic : bool
        True when the weights are the model's own (its generated Q, N, R apply).
    weight_values : dict
        The model's weight parameters as given (for its generated cost).
    """

    model: Model
    params: dict
    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C: np.ndarray
    D: np.ndarray
    w: np.ndarray | None
    symbolic: bool
    weight_values: dict
    generated_cost: tuple | None = None

    @property
    def matrices(self) -> tuple:
        return self.A, self.B1, self.B2, self.C, self.D

    def cost(self, where: str) -> tuple:
        """(Q, N, R) of eq. (14): the generated ones for the model's weights, else from C, D and w."""
        if self.w is None:
            raise TypeError(f"{where}: {self.model.name}'s cost needs its weights "
                            f"({', '.join(self.model.weights)}) or weights={{output: weight}}")
        if self.symbolic:
            return self.generated_cost
        T = lambda M: np.swapaxes(M, -1, -2)
        wC, wD = self.w[..., :, None] * self.C, self.w[..., :, None] * self.D
        Q, N, R = T(self.C) @ wC, T(self.C) @ wD, T(self.D) @ wD
        return (Q + T(Q)) / 2, N, (R + T(R)) / 2


def _weights(model: Model, weights, given: dict) -> tuple:
    """(w, symbolic): the output weights from the model's weight parameters, changed by ``weights``."""
    if weights is not None and not isinstance(weights, Mapping):
        raise TypeError(f"weights must be a mapping {{output name: weight}}; got {type(weights).__name__}")
    complete = len(given) == len(model.weights)
    if given and not complete:
        missing = [n for n in model.weights if n not in given]
        raise TypeError(f"{model.name}: missing weight(s) {', '.join(missing)} (give every weight of the cost, "
                        "or none)")
    w = model.output_weights(**given) if complete else None
    if not weights:
        return w, w is not None
    w = np.zeros(len(model.outputs)) if w is None else np.array(w, dtype=float)
    changes = {}
    for name, value in weights.items():
        if not isinstance(name, str) or name not in model.outputs:
            raise KeyError(f"weights: {model.name} has no output {name!r}; outputs are {', '.join(model.outputs)}")
        v = _array(f"weights[{name!r}]", value, 0)
        if (v < 0).any():
            raise ValueError(f"weights[{name!r}] must be nonnegative (a weight of J); got {v.min():g}")
        changes[model.output_index(name)] = v
    shape = np.broadcast_shapes(w.shape[:-1], *(v.shape for v in changes.values()))
    w = np.array(np.broadcast_to(w, shape + w.shape[-1:]))
    for i, v in changes.items():
        w[..., i] = v
    return w, False


def plant(model, values: Mapping, weights: Mapping | None = None) -> Plant:
    """The model's matrices at ``values`` (its parameters, and its weights when given), and the output weights.

    Parameters
    ----------
    model : str, path or Model
    values : mapping
        Every parameter of the model; its weight parameters (rho1, ...) all
        or none.
    weights : mapping {output name: weight}, optional
        Weights of outputs that replace the model's (or add to them, for an
        output the model's cost leaves out).
    """
    model = load_model(model)
    names = set(model.parameters) | set(model.weights)
    unknown = sorted(set(values) - names)
    if unknown:
        raise TypeError(f"{model.name}: unknown parameter or weight {', '.join(map(repr, unknown))}; parameters are "
                        f"{', '.join(model.parameters)}; weights are {', '.join(model.weights) or 'none'}")
    params = {n: values[n] for n in model.parameters if n in values}
    given = {n: values[n] for n in model.weights if n in values}
    A, B1, B2 = model.state_space(**params)  # names a missing parameter
    C, D = model.output_matrices(**params)
    # the generated eq. (14), which also checks the weights' values: computed once, kept for the design
    cost = model.cost(**params, **given) if len(given) == len(model.weights) else None
    w, symbolic = _weights(model, weights, given)
    if w is not None:
        try:
            np.broadcast_shapes(A.shape[:-2], w.shape[:-1])
        except ValueError:
            raise ValueError(f"weights: the output weights' batch shape {w.shape[:-1]} does not broadcast with the "
                             f"parameters' {A.shape[:-2]}") from None
    return Plant(model, params, A, B1, B2, C, D, w, symbolic, given, cost)
