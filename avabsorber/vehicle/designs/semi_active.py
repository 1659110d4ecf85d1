"""Semi-active laws on an actuator in parallel with a damper, and the pure force laws of such a damper.

The semi-active damper.  An actuator u whose two ends a (+u) and b (-u) are
those of a damper of damping c_nom is, with it, one semi-active damper of
total force on a

    F = -c_nom v + u,     v = za' - zb'

(u = 0 is the passive damper).  A real one gives F = -c v with c in
[c_min, c_max] only (dissipative: F v <= 0); :func:`semi_active_force` clips
a commanded u to that set, :func:`saturate` limits an active force and
:func:`actuator_rate` is the first-order lag with a rate limit of an
actuator.  The nonlinear simulation applies them; the design model is linear.

Linear laws (``design(model, control, ...)``), each the ideal two-sided law,
a state feedback u = -G x whose desired total force F is a linear function of
the states.  A law names a *target* end t of the pair (a coordinate such as
``"zs"`` or a body point such as ``"s.front"``) and asks

    force of the pair on t = -c zt' - c_passive (zt' - zo')

(a damper from t to an inertial reference beside a relative damper c_passive
to the other end o), so F = -c_passive v - s c zt' with s = +1 when t is the
end a and -1 when it is b, and u = F + c_nom v.  ``c_passive`` is by default
the damper's own c_nom (u = -s c zt': the sky damper added to the passive
suspension, so c = 0 is the passive design); ``c_passive=0`` is the pure
sky damper of Karnopp et al., whose ideal linear loop is not always stable
(it drives the other end with a non-dissipative force: on the absorber
pair the undamped absorber mass is then unstable, and the design says so):

- ``"skyhook"`` (Karnopp, Crosby and Harwood 1974): t the end on the comfort
  body (the body of the model's first comfort output), gain ``c_sky``;
- ``"groundhook"``: t the end on the road-holding body (the first
  road-holding output's) when the pair touches it, otherwise the pair's other
  end, gain ``c_ground``;
- ``"hybrid"`` (Ahmadian's hybrid): F = alpha F_sky + (1 - alpha) F_ground,
  ``alpha`` in [0, 1] (1 is skyhook, 0 groundhook);
- ``"clipped_optimal"`` (Tseng and Hrovat; Hrovat 1997): the LQR gain of the
  plant (the same as ``control="lqr"``), marked semi-active so that the
  nonlinear simulation clips its force with :func:`semi_active_force`.

On the suspension damper (``active_suspension``: +u on s, -u on n, parallel
to c) skyhook is Karnopp's -c_sky zs' on s and groundhook -c_ground zn' on n.
On the absorber damper (``absorber``: +u on d, -u on s, parallel to cd)
skyhook makes the absorber damper's force on the sprung mass -c_sky zs': the
absorber mass is the reaction mass of a sky damper on the body, effective
where the absorber mass moves little in space (above the absorber's tuning
frequency sqrt(kd/md) its inertia carries the reaction; far below it the
absorber follows the body and cannot react).  The pair does not touch the
wheel, so groundhook there hooks the absorber mass d to the ground
(-c_ground zd' on d): it damps the absorber mass in absolute terms, a
damper-to-ground tuned-mass absorber, whose spring kd then pulls the body
toward the still absorber mass.

Law arguments (keywords of :func:`~.design.design` and of the gradients):
``actuator`` (a control name, a sequence of them, or None for every control
of the model), ``damper`` (the damping parameter of the parallel damper, a
name or {actuator: name}; by default found from the model's structure:
the damper whose dA/dc is -b v^T with b the actuator's column of B2),
``target`` (a coordinate or body point, or {actuator: name}; for
``"hybrid"`` a pair (sky, ground) or {actuator: pair}), ``c_sky``,
``c_ground``, ``c_passive`` [N s/m] (finite, nonnegative, arrays broadcasting
to the batch) and ``alpha``.  Actuators not named get u = 0 (skyhook family) or keep the
LQR's force (clipped-optimal, fully active).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ...numerics._checks import _array, _nonnegative
from ..loop.closed_loop import SEMI_ACTIVE_LAWS, ClosedLoop, Controller
from ..models.actuator_forces import actuator_rate, saturate, semi_active_force

__all__ = ["LAWS", "SemiActiveDamper", "semi_active_force", "saturate", "actuator_rate"]

LAWS = SEMI_ACTIVE_LAWS
_KEYS = ("actuator", "damper", "target", "c_sky", "c_ground", "alpha", "c_passive")
_GAINS = {"skyhook": ("c_sky",), "groundhook": ("c_ground",), "hybrid": ("c_sky", "c_ground", "alpha"),
          "clipped_optimal": ()}


# ------------------------------------------------------------------------------------------- force laws


# ------------------------------------------------------------------------------------------- structure


@dataclass(frozen=True)
class SemiActiveDamper:
    """An actuator in parallel with a damper: one semi-active damper of force -c_nom v + u on ``a``.

    Attributes
    ----------
    actuator : str
        The control.
    damper : str
        The damping parameter of the parallel damper (c_nom).
    a, b : str
        The ends (a coordinate or a body point; b "" for the ground): +u on a, -u on b, v = za' - zb'.
    target : tuple of str
        The law's target end(s): (skyhook's, groundhook's) as the law uses them; () for clipped-optimal.
    """

    actuator: str
    damper: str
    a: str
    b: str
    target: tuple = ()


def _velocity_terms(model, name: str) -> tuple:
    """The velocity of a coordinate or body point as ((state index, sign, lever arm), ...)."""
    if name == "":
        return ()
    if name in model.body_points:
        terms = model.body_points[name]
    elif name + "'" in model.state_definitions:
        terms = ((name, 1, ""),)
    else:
        points = f"; body points {', '.join(model.body_points)}" if model.body_points else ""
        coordinates = [d[:-1] for d in model.state_definitions if d.endswith("'")]
        raise ValueError(f"{model.name}: {name!r} is not a coordinate with a velocity state "
                         f"({', '.join(coordinates)}){points}")
    return tuple((model.state_definitions.index(c + "'"), sign, arm) for c, sign, arm in terms)


def _velocity_row(model, name: str, params: Mapping, shape: tuple) -> np.ndarray:
    """The row r with r x the velocity of the point, shape (*S, n)."""
    row = np.zeros(shape + (model.n,))
    for i, sign, arm in _velocity_terms(model, name):
        row[..., i] += sign * (np.asarray(params[arm], dtype=float) if arm else 1.0)
    return row


def _velocity_row_derivative(model, name: str, names: tuple) -> np.ndarray:
    """d r / d names[k], shape (P, n): a lever arm moves its term by its sign."""
    d = np.zeros((len(names), model.n))
    for i, sign, arm in _velocity_terms(model, name):
        for k, n in enumerate(names):
            if n == arm:
                d[k, i] += sign
    return d


def _candidates(model) -> tuple:
    return tuple(d[:-1] for d in model.state_definitions if d.endswith("'")) + tuple(model.body_points) + ("",)


def _ends(model, cv: np.ndarray, params: Mapping, shape: tuple):
    """The ends (a, b) whose velocities give v = cv x, or None."""
    rows = {name: _velocity_row(model, name, params, shape) for name in _candidates(model)}
    scale = np.abs(cv).max()
    for a in rows:
        for b in rows:
            if a != b and a and np.abs(rows[a] - rows[b] - cv).max() <= 1e-9 * scale:
                return a, b
    return None


def _parallel(model, actuator: str, damper: str | None, params: Mapping, B2: np.ndarray):
    """(damper, a, b) of the damper in parallel with the actuator: dA/dc = -b v^T, b its column of B2."""
    kinds = getattr(model.module, "PARAMETER_KINDS", ())
    dampers = tuple(n for n, k in zip(model.parameters, kinds) if k == "damping")
    if damper is not None:
        if damper not in dampers:
            raise ValueError(f"damper must be a damping parameter of {model.name} ({', '.join(dampers) or 'none'}); "
                             f"got {damper!r}")
        dampers = (damper,)
    if not dampers:
        raise ValueError(f"{model.name}: actuator {actuator!r} has no damper in parallel (the model has no damping "
                         "parameter); a semi-active law needs a Damper between the actuator's two nodes")
    j = model.controls.index(actuator)
    b = B2[..., :, j]
    dA = model.state_space_derivatives(wrt=list(dampers), **params)[0]  # (*S, P, n, n)
    found = []
    for k, name in enumerate(dampers):
        d = dA[..., k, :, :]
        cv = -np.einsum("...i,...ij->...j", b, d) / np.einsum("...i,...i->...", b, b)[..., None]
        size = np.abs(d).max()
        if size == 0 or np.abs(d + b[..., :, None] * cv[..., None, :]).max() > 1e-9 * size:
            continue
        ends = _ends(model, cv, params, cv.shape[:-1])
        if ends is not None:
            found.append((name,) + ends)
    if not found:
        given = f"damper {damper!r} is not" if damper is not None else "no damper is"
        raise ValueError(f"{model.name}: {given} in parallel with actuator {actuator!r} (the same two nodes); a "
                         "semi-active law needs one, its damping c_nom the passive part of F = -c_nom v + u")
    if len(found) > 1:
        raise ValueError(f"{model.name}: dampers {', '.join(f[0] for f in found)} are all in parallel with actuator "
                         f"{actuator!r}; choose the semi-active one with damper=")
    return found[0]


def _role_point(model, role: str) -> str | None:
    """The coordinate or body point of the first output with the role: zs'' -> zs, z(s.seat)'' -> s.seat."""
    names = model.outputs_with_role(role)
    if not names:
        return None
    text = model.module.OUTPUT_DEFINITIONS[model.output_index(names[0])].split(" ")[0].rstrip("'")
    return text[2:-1] if text.startswith("z(") and text.endswith(")") else text


def _touches(model, end: str, point: str | None) -> bool:
    """Whether ``end`` is ``point`` or a point of the body that has ``point``'s coordinate."""
    if point is None or not end:
        return False
    if end == point:
        return True
    coords = {c for c, _, _ in model.body_points.get(end, ((end, 1, ""),))}
    other = {c for c, _, _ in model.body_points.get(point, ((point, 1, ""),))}
    return bool(coords & other) and point not in model.body_points


def _default_targets(model, a: str, b: str) -> tuple:
    """(skyhook's, groundhook's) targets: the comfort body's end; the road-holding body's, else the other end."""
    comfort, road = _role_point(model, "comfort"), _role_point(model, "road_holding")
    sky = next((e for e in (a, b) if _touches(model, e, comfort)), None)
    ground = next((e for e in (a, b) if _touches(model, e, road)), None)
    if ground is None and sky is not None:
        ground = b if sky == a else a
    return sky, ground


def _per_actuator(name: str, value, actuators: tuple):
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(actuators))
        if unknown:
            raise ValueError(f"{name}: keys must be the law's actuators ({', '.join(actuators)}); got "
                             f"{', '.join(map(repr, unknown))}")
        return {a: value.get(a) for a in actuators}
    if value is not None and len(actuators) > 1:
        raise TypeError(f"{name}: with several actuators ({', '.join(actuators)}) give {{actuator: ...}}; got "
                        f"{value!r}")
    return {a: value for a in actuators}


# ------------------------------------------------------------------------------------------- arguments


def _law_arguments(control: str, values: dict) -> dict:
    """Pop the law's keywords from ``values`` (the model's values stay); refused for other controls."""
    given = {k: values.pop(k) for k in _KEYS if k in values}
    if control not in LAWS:
        if given:
            raise TypeError(f"{', '.join(f'{k}=' for k in given)} are for the semi-active controls "
                            f"({', '.join(LAWS)}), not control={control!r}")
        return {}
    need = _GAINS[control]
    missing = [k for k in need if k not in given]
    if missing:
        raise TypeError(f"control={control!r} needs {', '.join(f'{k}=' for k in missing)} "
                        "(gains in N*s/m; alpha in [0, 1])")
    extra = [k for k in ("c_sky", "c_ground", "alpha", "c_passive") if k in given and k not in need
             and not (k == "c_passive" and control != "clipped_optimal")]
    if extra:
        raise TypeError(f"control={control!r} does not use {', '.join(f'{k}=' for k in extra)}")
    for k in ("c_sky", "c_ground", "c_passive"):
        if k in given:
            given[k] = _nonnegative(f"{k} (the law's damping gain, N*s/m)", given[k])
    if "alpha" in given:
        alpha = _array("alpha (the hybrid's share of skyhook)", given["alpha"], 0)
        if ((alpha < 0) | (alpha > 1)).any():
            raise ValueError(f"alpha must lie in [0, 1] (1 is skyhook, 0 groundhook); got {given['alpha']!r}")
        given["alpha"] = alpha
    return given


def _actuators(model, actuator) -> tuple:
    if actuator is None:
        return model.controls
    names = (actuator,) if isinstance(actuator, str) else tuple(actuator)
    unknown = [a for a in names if a not in model.controls]
    if unknown or not names or len(set(names)) != len(names):
        raise ValueError(f"actuator must name controls of {model.name} ({', '.join(model.controls)}), each once; "
                         f"got {actuator!r}")
    return names


def _dampers(model, control: str, law: dict, params: Mapping, B2: np.ndarray) -> tuple:
    """The law's semi-active dampers, one per actuator, with their targets checked."""
    actuators = _actuators(model, law.get("actuator"))
    dampers = _per_actuator("damper", law.get("damper"), actuators)
    targets = _per_actuator("target", law.get("target"), actuators)
    out = []
    for act in actuators:
        name, a, b = _parallel(model, act, dampers[act], params, B2)
        if control == "clipped_optimal":
            if targets[act] is not None:
                raise TypeError("target= is for the skyhook family; clipped_optimal follows the LQR gain")
            out.append(SemiActiveDamper(act, name, a, b))
            continue
        sky, ground = _default_targets(model, a, b)
        given = targets[act]
        if given is not None:
            if control == "hybrid":
                if isinstance(given, str) or len(given) != 2:
                    raise ValueError(f"target for control='hybrid' is a pair (skyhook's, groundhook's); got {given!r}")
                sky, ground = given
            elif control == "skyhook":
                sky = given
            else:
                ground = given
        chosen = {"skyhook": (sky,), "groundhook": (ground,), "hybrid": (sky, ground)}[control]
        for t in chosen:
            if t is None:
                raise ValueError(f"{model.name}: no default target for {control} on actuator {act!r} (ends {a!r}, "
                                 f"{b!r}); give target=")
            if t not in (a, b):
                raise ValueError(f"target {t!r} of actuator {act!r} must be one of its ends {a!r}, {b!r} (the law's "
                                 "force acts on them)")
        out.append(SemiActiveDamper(act, name, a, b, chosen))
    return tuple(out)


# ------------------------------------------------------------------------------------------- gains


def _terms(law: dict, control: str, unit: SemiActiveDamper) -> list:
    """[(gain array, target)] of the desired force: c zt' terms of F."""
    if control == "skyhook":
        return [(law["c_sky"], unit.target[0])]
    if control == "groundhook":
        return [(law["c_ground"], unit.target[0])]
    alpha = law["alpha"]
    return [(alpha * law["c_sky"], unit.target[0]), ((1 - alpha) * law["c_ground"], unit.target[1])]


def _law_gain(model, control: str, law: dict, units: tuple, params: Mapping, shape: tuple) -> np.ndarray:
    """G of u = -G x: u = F + c_nom v, F = -sum s c zt' (s = +1 on a, -1 on b)."""
    gains = [np.shape(g) for u in units for g, _ in _terms(law, control, u)]
    shape = np.broadcast_shapes(shape, *gains)
    G = np.zeros(shape + (model.m, model.n))
    for unit in units:
        j = model.controls.index(unit.actuator)
        v = _velocity_row(model, unit.a, params, shape) - _velocity_row(model, unit.b, params, shape)
        row = np.zeros(shape + (model.n,))
        if law.get("c_passive") is not None:  # else c_passive = c_nom: the damper's own part cancels
            row = (np.asarray(law["c_passive"]) - np.asarray(params[unit.damper], dtype=float))[..., None] * v
        for c, t in _terms(law, control, unit):
            s = 1.0 if t == unit.a else -1.0
            row = row + s * np.asarray(c)[..., None] * _velocity_row(model, t, params, shape)
        G[..., j, :] = row
    return G


def _law_gain_derivative(model, control: str, law: dict, units: tuple, params: Mapping, names: tuple,
                         shape: tuple) -> np.ndarray:
    """dG / d names[k], shape (*S, P, m, n): a given c_passive leaves c_nom moving -v; a lever arm moves its rows."""
    P = len(names)
    dG = np.zeros(shape + (P, model.m, model.n))
    for unit in units:
        j = model.controls.index(unit.actuator)
        v = _velocity_row(model, unit.a, params, shape) - _velocity_row(model, unit.b, params, shape)
        dv = _velocity_row_derivative(model, unit.a, names) - _velocity_row_derivative(model, unit.b, names)
        d = np.zeros(shape + (P, model.n))
        if law.get("c_passive") is not None:
            c_nom = np.asarray(params[unit.damper], dtype=float)[..., None, None]
            d = (np.asarray(law["c_passive"])[..., None, None] - c_nom) * dv
            d = d - np.array([1.0 if n == unit.damper else 0.0 for n in names])[:, None] * v[..., None, :]
        for c, t in _terms(law, control, unit):
            s = 1.0 if t == unit.a else -1.0
            d = d + s * np.asarray(c)[..., None, None] * _velocity_row_derivative(model, t, names)
        dG[..., j, :] = d
    return dG


def _semi_active(p, control: str, law: dict, tracks, errors: str, rtol: float, speed) -> ClosedLoop:
    """The linear loop of a semi-active law: the ideal two-sided state feedback (the module docstring)."""
    from .state_feedback import _assemble, _lqr, _wide

    model = p.model
    A, B1, B2, C, D = p.matrices
    units = _dampers(model, control, law, p.params, B2)
    if control == "clipped_optimal":
        Q, N, R = p.cost("lqr")
        result, outcome = _lqr(A, B2, Q, N, R, errors, rtol)
        G, A_cl = result.G, result.A_cl
    else:
        from ...numerics.outcome import BatchOutcome

        G = _law_gain(model, control, law, units, p.params, A.shape[:-2])
        result, A_cl = None, A - B2 @ G
        outcome = BatchOutcome.none(A_cl.shape[:-2])
    shape = np.broadcast_shapes(A_cl.shape[:-2], tracks.shape)
    G = _wide(shape, G)
    gains = {k: law[k] for k in ("c_sky", "c_ground", "alpha", "c_passive") if k in law}
    controller = Controller(control, lqr=result, semi_active=units, law=gains)
    return _assemble(p, _wide(shape, A_cl), _wide(shape, B1), _wide(shape, C) - _wide(shape, D) @ G, G, controller,
                     outcome, errors, tracks, speed)
