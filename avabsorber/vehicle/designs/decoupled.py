"""The half car at dynamic index 1, as two quarter cars side by side (front and rear).

A rigid body of mass ms and pitch inertia Iy on a front and a rear
suspension at distances a and b from its centre of gravity (wheelbase
L = a + b) has the mass matrix, in the vertical displacements zf and zr of
its front and rear points (z = (b zf + a zr) / L, theta = (zf - zr) / L),

    M = [[ms b^2 + Iy, ms a b - Iy], [ms a b - Iy, ms a^2 + Iy]] / L^2.

At the dynamic index Iy / (ms a b) = 1 it is diagonal: the body behaves as
two independent sprung masses ms b / L (front) and ms a / L (rear), and the
half car is two quarter cars.  :func:`decoupled_half_car` builds that model
from any quarter-car model of the catalogue, with front and rear road
columns, the heave and pitch accelerations as outputs, and the cost the sum
of the two quarter cars' costs.  It is the independent reference for a
derived half car at dynamic index 1, and a two-road model whose exact
answers are known in closed form.
"""

from __future__ import annotations

import types

import numpy as np

from ..models.model import Model, load_model

__all__ = ["decoupled_half_car"]

_ENDS = ("front", "rear")


def decoupled_half_car(quarter="conventional") -> Model:
    """The half car at dynamic index 1 made of two copies of a quarter-car model.

    Parameters
    ----------
    quarter : str, path or Model
        A quarter-car model with the parameter ``ms`` (sprung mass) and the
        output ``sprung_acceleration``.

    Returns
    -------
    Model
        Parameters ``ms``, ``a``, ``b`` (centre of gravity to the front and
        rear axle [m]) and every other parameter of ``quarter`` twice, as
        ``<name>_front`` and ``<name>_rear``; the quarter's weights, shared.
        States ``front_<state>`` then ``rear_<state>``; disturbances
        ``d_front``, ``d_rear``; controls ``<control>_front``, ``<control>_rear``;
        outputs ``front_<output>``, ``rear_<output>``, then
        ``heave_acceleration`` = (b zf'' + a zr'') / L and
        ``pitch_acceleration`` = (zf'' - zr'') / L [rad/s^2]; cost: the sum
        of the front and rear quarter-car costs.  ``ROAD_POSITIONS`` records
        the contacts at ``a`` ahead of and ``b`` behind the centre of gravity
        (:func:`~avabsorber.vehicle.delay.model_tracks`).
    """
    q = load_model(quarter)
    if "ms" not in q.parameters or "sprung_acceleration" not in q.outputs:
        raise ValueError(f"quarter must be a quarter-car model with parameter 'ms' and output "
                         f"'sprung_acceleration'; {q.name} has parameters {', '.join(q.parameters)}")
    if len(q.disturbances) != 1:
        raise ValueError(f"quarter must have one road input; {q.name} has {len(q.disturbances)}")
    own = tuple(p for p in q.parameters if p != "ms")
    params = ("ms", "a", "b") + tuple(f"{p}_{e}" for e in _ENDS for p in own)
    units = dict(zip(q.parameters, q.parameter_units))
    acc = q.output_index("sprung_acceleration")

    def split(values: dict) -> list:
        ms, a, b = (np.asarray(values[k], dtype=float) for k in ("ms", "a", "b"))
        if (np.asarray(a) <= 0).any() or (np.asarray(b) <= 0).any():
            raise ValueError("a and b (centre of gravity to the axles, m) must be positive")
        L = a + b
        return [dict({p: values[f"{p}_{e}"] for p in own}, ms=ms * share / L) for e, share in zip(_ENDS, (b, a))]

    def diag(F, R):
        shape = np.broadcast_shapes(F.shape[:-2], R.shape[:-2])
        out = np.zeros(shape + (F.shape[-2] + R.shape[-2], F.shape[-1] + R.shape[-1]))
        out[..., :F.shape[-2], :F.shape[-1]] = F
        out[..., F.shape[-2]:, F.shape[-1]:] = R
        return out

    def state_space(**values):
        f, r = (q.state_space(**v) for v in split(values))
        return tuple(diag(F, R) for F, R in zip(f, r))

    def outputs(**values):
        f, r = (q.output_matrices(**v) for v in split(values))
        C, D = diag(f[0], r[0]), diag(f[1], r[1])
        a, b = (np.asarray(values[k], dtype=float)[..., None] for k in ("a", "b"))
        p = len(q.outputs)
        zf, zr = (C[..., acc, :], D[..., acc, :]), (C[..., p + acc, :], D[..., p + acc, :])
        rows_C = [(b * zf[0] + a * zr[0]) / (a + b), (zf[0] - zr[0]) / (a + b)]
        rows_D = [(b * zf[1] + a * zr[1]) / (a + b), (zf[1] - zr[1]) / (a + b)]
        shape_C = np.broadcast_shapes(C.shape[:-2], *(x.shape[:-1] for x in rows_C))
        shape_D = np.broadcast_shapes(D.shape[:-2], *(x.shape[:-1] for x in rows_D))
        C = np.concatenate([np.broadcast_to(C, shape_C + C.shape[-2:]),
                            np.stack([np.broadcast_to(x, shape_C + x.shape[-1:]) for x in rows_C], axis=-2)], -2)
        D = np.concatenate([np.broadcast_to(D, shape_D + D.shape[-2:]),
                            np.stack([np.broadcast_to(x, shape_D + x.shape[-1:]) for x in rows_D], axis=-2)], -2)
        return C, D

    def cost(**values):
        weights = {w: values.pop(w) for w in q.weights}
        f, r = (q.cost(**v, **weights) for v in split(values))
        Q, N, R = diag(f[0], r[0]), diag(f[1], r[1]), diag(f[2], r[2])
        return Q, N, R

    outs = tuple(f"{e}_{o}" for e in _ENDS for o in q.outputs) + ("heave_acceleration", "pitch_acceleration")
    mod = types.ModuleType(f"decoupled_{q.name}")
    mod.__dict__.update(
        NAME=f"decoupled_{q.name}", PARAMETERS=params,
        PARAMETER_UNITS=("kg", "m", "m") + tuple(units[p] for e in _ENDS for p in own),
        WEIGHTS=q.weights,
        STATES=tuple(f"{e}_{s}" for e in _ENDS for s in q.states),
        STATE_DEFINITIONS=tuple(f"{e}: {s}" for e in _ENDS for s in q.state_definitions),
        STATE_UNITS=q.state_units * 2,
        CONTROLS=tuple(f"{c}_{e}" for e in _ENDS for c in q.controls),
        DISTURBANCES=("d_front", "d_rear"), ROAD_POSITIONS=("a", "-b"), OUTPUTS=outs,
        OUTPUT_UNITS=q.output_units * 2 + ("m/s^2", "rad/s^2"),
        OUTPUT_ROLES=tuple(q.output_roles[o] for _ in _ENDS for o in q.outputs) + ("comfort", "comfort"),
        COST=tuple((f"{e}_{o}", w) for e in _ENDS for o, w in q.cost_terms),
        INPUTS_SHA256=getattr(q.module, "INPUTS_SHA256", "0" * 64),
        state_space=state_space, outputs=outputs, cost=cost)
    return Model(mod, source=f"decoupled_half_car({q.source!r})")
