"""Compare the shipped layouts on equal terms: comfort against road holding.

Every layout starts from the paper's reference quarter car (Table 1) and the
paper's cost and weights (eq. 12, Section 4.1).  Absorbers add the same mass,
ms/20, tuned by Den Hartog's rule (eq. 17) on the mode they target (the body
for the body absorber, the wheel hop for the wheel absorber, primary mass mn
on k + kp).  The seat model keeps the total sprung mass: its seat-and-driver
mass is taken out of ms.  The inerter's inertance is the one that minimises J.
Each layout's suspension damping is swept over the paper's xi range and the
design that minimises J is marked, as in the paper's procedure.

Models given by the user (:func:`compare_models`, ``avabsorber compare A.py
B.py ...``) are compared beside them: a shipped name without values is its
row(s) of the equal-terms comparison; a generated file (or a shipped name
with values) is evaluated at exactly the values of its ``--values`` entry
(:mod:`.values`), passive and, when it has actuators, LQR with its weights
(no sweep: ``xi_opt`` is null).

Beyond r.m.s. values every row reports the ISO 2631-1 Wk-weighted r.m.s.
a_w of each acceleration output (``aw_<output>``), exact by the H2 route
(:func:`~avabsorber.vehicle.iso2631.weighted_rms`), on the same road.

Half and full cars (:func:`compare_cars`, a second section of the same
comparison): the car of :mod:`.cars` (Ikenaga et al. 2000) as a half car
(one side: ``half_car``) and as a full car (``full_car``), conventional, with
passive absorbers at every corner and with active ones (LQR of the model's
cost), at its published dampers, on the same road and speed.  The rear
wheels see the front road tau = L / V later (L = a + b) and the left and
right tracks are independent, each of intensity W (intensity matrix
W I, :func:`~avabsorber.vehicle.delay.left_right_intensity`).  Every number
is exact in the delay: the state covariance in closed form
(:func:`~avabsorber.vehicle.loop.closed_loop.rms`,
:func:`~avabsorber.vehicle.loop.closed_loop.J`, :func:`~avabsorber.vehicle.measures.iso2631.weighted_rms`), no Pade approximant (the LQR gain is the
model's own, which ignores the delay).  Beside the half car stands its
quarter-car view: the front and rear corners as two independent quarter
cars of sprung masses ms b / L and ms a / L
(:func:`~avabsorber.vehicle.decoupled.decoupled_half_car`), which is the
half car exactly at the dynamic index Iy / (ms a b) = 1 (this car's is 0.92).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..vehicle import road
from ..vehicle.designs.decoupled import decoupled_half_car
from ..vehicle.loop.delayed_covariance import delayed_state_covariance
from ..vehicle.roads.tracks import left_right_intensity
from ..vehicle.designs.design import design as _loop_of
from ..vehicle.measures.iso2631 import append_weighting, weighted_rms
from ..vehicle.models.model import load_model
from ..vehicle.studies.sweep import sweep
from ..vehicle.designs.tuning import damping_from_ratio, den_hartog
from ..vehicle import cars
from .paper import data as paper

__all__ = ["SEAT", "INERTANCES", "CAR_MODELS", "PITCH_WEIGHT", "QUARTER_VIEW", "OUTPUT_FILES", "LayoutResult",
           "CarResult", "road_intensity", "compare_layouts", "compare_cars", "compare_models", "compared_models",
           "design_values", "table", "car_table", "markdown_table", "markdown", "write_comparison"]

# Seat and driver on one corner: 20 kg, 4 Hz seat mode, 30 % damping.
SEAT = {"mh": 20.0, "f_hz": 4.0, "zeta": 0.3}
# Inertances tried for the inerter suspension [kg].
INERTANCES = np.linspace(0.0, 200.0, 81)
# The shipped models of the section "half and full cars".
CAR_MODELS = ("half_car", "half_car_absorbers", "full_car", "full_car_absorbers")
# rho0 of the cars' J: pitch and roll accelerations [rad/s^2] weighed as the vertical acceleration 1 m
# from the centre of mass [(m/s^2)^2 / (rad/s^2)^2].
PITCH_WEIGHT = 1.0
# The view of the rows that model a half car as its two corners (decoupled_half_car).
QUARTER_VIEW = "quarter-car view"
# What write_comparison writes (the figures' names are figures.COMPARISON_FIGURE and figures.CARS_FIGURE).
OUTPUT_FILES = ("compare_layouts.png", "compare_cars.png", "compare_layouts.md", "compare_layouts.json")


@dataclass(frozen=True)
class LayoutResult:
    """One layout's xi sweep and its J-optimal design (or one design at given values: xi = [nan]).

    ``values`` holds the parameters and weights of the J-optimal design (or
    the given ones); ``a_w`` its ISO 2631-1 Wk-weighted r.m.s. of each
    acceleration output [m/s^2] on the comparison's road.
    """

    label: str
    model: str
    active: bool
    added_mass: float
    xi: np.ndarray
    J: np.ndarray
    rms: dict  # output -> array over xi (on the paper's class C road at 25 m/s)
    xi_opt: float
    extra: dict
    values: dict = field(default_factory=dict)
    a_w: dict = field(default_factory=dict)
    roles: dict = field(default_factory=dict)  # output -> role (Model.output_roles): what each column reads


@dataclass(frozen=True)
class CarResult:
    """One design of the section "half and full cars": exact r.m.s., J and a_w with the wheelbase delay.

    ``model`` is the shipped model of the row; for a quarter-car view
    (``view == QUARTER_VIEW``) the half-car model it views, while ``values``
    are those of its :func:`~avabsorber.vehicle.decoupled.decoupled_half_car`
    model.  ``rms`` holds every output [SI units] (a quarter-car view adds
    ``seat_acceleration``, heave plus ``ld`` times pitch), ``J`` is J / W
    with W the intensity of one track, ``a_w`` the ISO 2631-1 Wk a_w of the
    heave and seat accelerations [m/s^2].
    """

    label: str
    model: str
    view: str
    active: bool
    values: dict
    rms: dict
    J: float
    a_w: dict
    roles: dict = field(default_factory=dict)  # output -> role (Model.output_roles)


def _designs(p: dict) -> list:
    ms, mn, k, kp = p["ms"], p["mn"], p["k"], p["kp"]
    md = paper.ABSORBER_MASS_RATIO * ms
    kw, cw = (float(v) for v in den_hartog(mn, md, k + kp))
    mh = SEAT["mh"]
    ks = mh * (2 * np.pi * SEAT["f_hz"]) ** 2
    cs = 2 * SEAT["zeta"] * np.sqrt(ks * mh)
    quarter = {"ms": ms, "mn": mn, "k": k, "kp": kp}
    body = quarter | {"md": md, "kd": p["kd"], "cd": p["cd"]}
    wheel = quarter | {"mw": md, "kw": kw, "cw": cw}
    seat = body | {"ms": ms - mh, "mh": mh, "ks": ks, "cs": cs}
    out = [("conventional", "conventional", False, 0.0, quarter, {})]
    for active in (False, True):
        kind = "active" if active else "passive"
        out.append((f"body absorber, {kind}", "absorber", active, md, body, {}))
        out.append((f"wheel absorber, {kind}", "wheel_absorber", active, md, wheel, {"kw": kw, "cw": cw}))
        out.append((f"seat + body absorber, {kind}", "seat_absorber", active, md, seat, {"mh": mh, "ks": ks, "cs": cs}))
    out.append(("inerter suspension", "inerter_suspension", False, 0.0, quarter, {}))
    out.append(("active suspension", "active_suspension", True, 0.0, quarter, {}))
    return out


def _check_xi(xi) -> np.ndarray:
    try:
        arr = np.asarray(xi, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"xi must be a 1-D sequence of suspension damping ratios; got {xi!r}") from None
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"xi must be a non-empty 1-D sequence of suspension damping ratios; got shape {arr.shape}")
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValueError(f"xi (suspension damping ratios) must be finite and positive; got {xi!r}")
    return arr


def road_intensity() -> float:
    """The comparison's road: the paper's W = 2 pi Gr V, class C at 25 m/s [m^2/s]."""
    return float(road.paper_intensity(paper.ROAD["road_class"], paper.ROAD["V"]))


def _a_w(closed_loop, W: float) -> dict:
    """ISO 2631-1 Wk a_w of every comfort output that is a vertical acceleration (unit m/s^2) of a single design."""
    m = closed_loop.model
    return {o: float(weighted_rms(closed_loop, W, o, "Wk")) for o in _comfort_accelerations(m.output_roles,
                                                                                             m.output_units, m.outputs)}


def _comfort_accelerations(roles: dict, units: tuple, outputs: tuple) -> tuple:
    """The comfort outputs in m/s^2 (ISO 2631's vertical accelerations; angular ones are rad/s^2), in order."""
    return tuple(o for o, u in zip(outputs, units) if roles.get(o) == "comfort" and u == "m/s^2")


def _design(model, active: bool, values: dict):
    return _loop_of(model, "lqr" if active else "passive", **values)


def compared_models() -> tuple:
    """The shipped models of the equal-terms comparison (each has a design there), the cars' last."""
    return tuple(dict.fromkeys(d[1] for d in _designs(paper.reference_parameters()))) + CAR_MODELS


def _check_models(models) -> tuple | None:
    if models is None:
        return None
    known = set(compared_models())
    if isinstance(models, str) or not all(isinstance(m, str) for m in models):
        raise TypeError(f"models must be a sequence of shipped model names ({', '.join(sorted(known))}); "
                        f"got {models!r}")
    unknown = [m for m in models if m not in known]
    if unknown:
        raise ValueError(f"models: {', '.join(map(repr, unknown))} not in the comparison; "
                         f"its models are {', '.join(sorted(known))}")
    return tuple(models)


def compare_layouts(xi=paper.XI_GRID, models=None) -> list:
    """Sweep every layout over the damping ratios ``xi`` (1-D, positive), then the half and full cars.

    A list of :class:`LayoutResult` (the quarter-car layouts) followed by
    the :class:`CarResult` rows of :func:`compare_cars` (not swept: the
    cars keep their published dampers).  xi = c / (2 sqrt(ms k)) with the
    reference car's ms and k, the same c for every layout; the paper's
    Figure 2 grid by default.
    ``models`` (shipped names) keeps only their rows; all by default.
    """
    xi = _check_xi(xi)
    models = _check_models(models)
    p = paper.reference_parameters()
    W = road_intensity()
    c = damping_from_ratio(xi, p["ms"], p["k"])
    results = []
    for label, model, active, added, values, extra in _designs(p):
        if models is not None and model not in models:
            continue
        weights = dict(paper.WEIGHTS_ACTIVE if active else paper.WEIGHTS_PASSIVE)
        names = load_model(model).weights
        weights = {w: weights[w] for w in names}
        extra = dict(extra)
        if model == "inerter_suspension":
            grid = sweep(model, control="passive", **values, c=c[:, None], b=INERTANCES[None, :], **weights, W=W)
            j = int(np.argmin(grid.J.min(axis=0)))
            extra["b"] = float(INERTANCES[j])
            values = values | {"b": extra["b"]}
        res = sweep(model, control="lqr" if active else "passive", **values, c=c, **weights, W=W)
        i = int(np.argmin(res.J))
        best = {k: float(v) for k, v in values.items()} | {"c": float(c[i])} | weights
        a_w = _a_w(_design(model, active, best), W)
        results.append(LayoutResult(label, model, active, added, xi, res.J / W, res.rms, float(xi[i]), extra,
                                    best, a_w, load_model(model).output_roles))
    return results + compare_cars(models=CAR_MODELS if models is None else tuple(m for m in models
                                                                                  if m in CAR_MODELS))


# --------------------------------------------------------------------------- half and full cars


def _car_weights(model, active: bool) -> dict:
    """The paper's weights (Section 4.1; rho3 = 0 for a passive design) and rho0, those the model has."""
    w = dict(paper.WEIGHTS_ACTIVE if active else paper.WEIGHTS_PASSIVE, rho0=PITCH_WEIGHT)
    return {k: w[k] for k in model.weights}


def _quarter_view_values(absorbers: bool) -> dict:
    """The half car of :mod:`.cars` as the parameters of its decoupled_half_car model (front and rear corners)."""
    c, ab = cars.HALF_CAR, cars.ABSORBERS
    values = {"ms": c["ms"], "a": c["a"], "b": c["b"]}
    for end, t in (("front", "f"), ("rear", "r")):
        values |= {f"mn_{end}": c[f"mn{t}"], f"k_{end}": c[f"k{t}"], f"c_{end}": c[f"c{t}"], f"kp_{end}": c[f"kt{t}"]}
        if absorbers:
            values |= {f"md_{end}": ab[f"md{t}"], f"kd_{end}": ab[f"kd{t}"], f"cd_{end}": ab[f"cd{t}"]}
    return values


def _car_designs() -> list:
    """(label, shipped model, view, model to design or None for the shipped one, control, parameter values)."""
    V = paper.ROAD["V"]
    half = dict(cars.HALF_CAR)
    full = dict(cars.FULL_CAR, w0=cars.road_cutoff(V))  # the road's cut-off (0.01 cycle/m) at this speed
    out = []
    for view, name, base in (("half car", "half_car", half), ("full car", "full_car", full)):
        out += [(f"{view}, conventional", name, view, None, "passive", base),
                (f"{view}, passive absorbers", f"{name}_absorbers", view, None, "passive", base | cars.ABSORBERS),
                (f"{view}, active absorbers (LQR)", f"{name}_absorbers", view, None, "lqr", base | cars.ABSORBERS)]
        if view == "half car":
            out += [(f"{QUARTER_VIEW}, conventional", "half_car", QUARTER_VIEW, "conventional", "passive",
                     _quarter_view_values(False)),
                    (f"{QUARTER_VIEW}, passive absorbers", "half_car_absorbers", QUARTER_VIEW, "absorber", "passive",
                     _quarter_view_values(True)),
                    (f"{QUARTER_VIEW}, active absorbers (LQR)", "half_car_absorbers", QUARTER_VIEW, "absorber", "lqr",
                     _quarter_view_values(True))]
    return out


def _track_intensity(loop, W: float):
    """W of one track, or W I for independent left and right tracks."""
    if loop.tracks.q == 1:
        return W
    if loop.tracks.q == 2:
        return left_right_intensity(W, 0.0)
    raise ValueError(f"{loop.model.name}: {loop.tracks.q} road tracks; the comparison knows one (a half car) "
                     "or two (left and right)")


def _seat_rows(model) -> dict:
    """The accelerations whose a_w a row reports, each a combination {output: coefficient} of outputs.

    Heave and seat as the model has them; a quarter-car view (no seat output)
    has its seat ``ld`` ahead of the centre of mass, z'' + ld theta'' with
    its pitch theta = (zf - zr) / L positive front up.
    """
    rows = {o: {o: 1.0} for o in ("heave_acceleration", "seat_acceleration") if o in model.outputs}
    if "seat_acceleration" not in rows and {"heave_acceleration", "pitch_acceleration"} <= set(model.outputs):
        rows["seat_acceleration"] = {"heave_acceleration": 1.0, "pitch_acceleration": cars.HALF_CAR["ld"]}
    return rows


def _exact_measures(loop, W, combinations: dict) -> tuple:
    """r.m.s. of every output and of each combination, its Wk a_w, and J: one covariance, exact in the delay.

    The exact routes' closed loop (A, B, C) of ``loop`` gets one more output
    row c_k = sum_o w_o C_o per combination and a Wk filter in series with
    each (:func:`~avabsorber.vehicle.iso2631.append_weighting`); the state
    covariance X of that system with the delayed road columns
    (:func:`~avabsorber.vehicle.delay.delayed_state_covariance`, closed
    form) gives every r.m.s. sqrt(diag(C_a X C_a^T)), and
    J = sum_i w_i E[y_i^2] (eq. 12) over the model's outputs.

    Returns
    -------
    (rms, a_w, J) : dict {output or combination: r.m.s.}, dict {combination: a_w}, float
    """
    A, B, C, tracks = loop.A, loop.B1, loop.C, loop.tracks
    p, k = C.shape[-2], len(combinations)
    rows = [sum(w * C[loop.model.output_index(o)] for o, w in combo.items()) for combo in combinations.values()]
    Ca = np.vstack([C, *rows]) if rows else C
    for j in range(k):
        A, B, Ca, _ = append_weighting(A, B, Ca, p + j, "Wk")
    X = delayed_state_covariance(A, B, tracks, W)
    variance = np.einsum("ij,jk,ik->i", Ca, X, Ca)
    rms = dict(zip(loop.outputs, np.sqrt(variance[:p]).tolist()))
    rms |= dict(zip(combinations, np.sqrt(variance[p:p + k]).tolist()))
    a_w = dict(zip(combinations, np.sqrt(variance[p + k:]).tolist()))
    return rms, a_w, float(np.asarray(loop.output_weights) @ variance[:p])


def _car_row(label: str, of: str, view: str, model, control: str, values: dict, weights: dict, V: float,
             W: float) -> CarResult:
    """One design at the wheelbase delay of speed V, everything exact in the delay."""
    model = load_model(model)
    loop = _loop_of(model, control, speed=V, order=4 if control == "preview" else None, **values, **weights)
    rms, a_w, J = _exact_measures(loop, _track_intensity(loop, W), _seat_rows(model))
    return CarResult(label, of, view, control != "passive", dict(values) | weights, rms, J / W, a_w,
                     model.output_roles)


def compare_cars(models=None) -> list:
    """The section "half and full cars": a list of :class:`CarResult`.

    The half car of :mod:`.cars` (one side), its quarter-car view and the
    full car, each conventional, with passive absorbers and with active
    absorbers (LQR), at the comparison's road and speed
    (:func:`road_intensity`, ``paper.ROAD["V"]``), rear wheels tau = (a + b) / V
    behind the front ones, left and right tracks independent; r.m.s., J and
    a_w exact in the delay.  J = E[y^T diag(w) y] of the model's cost with
    the paper's weights and rho0 = :data:`PITCH_WEIGHT` on pitch and roll
    (a quarter-car view's J is the sum of its two quarter cars' costs: no
    pitch term).

    Parameters
    ----------
    models : sequence of str, optional
        Names of :data:`CAR_MODELS` to keep (a quarter-car view goes with the
        half-car model it views); all by default.
    """
    models = CAR_MODELS if models is None else _check_models(models)
    unknown = [m for m in models if m not in CAR_MODELS]
    if unknown:
        raise ValueError(f"models: {', '.join(map(repr, unknown))} not among the cars; they are "
                         f"{', '.join(CAR_MODELS)}")
    V, W = paper.ROAD["V"], road_intensity()
    rows = []
    for label, of, view, design, control, values in _car_designs():
        if of in models:
            model = decoupled_half_car(design) if design else load_model(of)
            rows.append(_car_row(label, of, view, model, control, values,
                                 _car_weights(model, control != "passive"), V, W))
    return rows


def _car_at_values(given: str, model, values: dict, W: float) -> list:
    """A several-road model at given values, passive and (with actuators) LQR, with the wheelbase delay."""
    params, weights = model.split_values(values)
    view = "full car" if len(model.disturbances) > 2 else "half car"
    return [_car_row(f"{given}, {'LQR' if control == 'lqr' else 'passive'} at given values", model.name, view,
                     model, control, params, weights, paper.ROAD["V"], W)
            for control in (("passive", "lqr") if model.m else ("passive",))]

def _at_values(given: str, model, values: dict, active: bool, W: float) -> LayoutResult:
    """One design of ``model`` at ``values`` (passive or LQR) as a one-point :class:`LayoutResult`."""
    cl = _design(model, active, values)
    rms = {o: np.atleast_1d(v) for o, v in cl.rms(W=W).items()}
    J = np.atleast_1d(float(cl.J(W=W)) / W)
    kind = "LQR" if active else "passive"
    return LayoutResult(f"{given}, {kind} at given values", model.name, active, float("nan"),
                        np.array([np.nan]), J, rms, float("nan"), {}, dict(values), _a_w(cl, W), model.output_roles)


def _several_contacts(model) -> bool:
    """A model of several road contacts whose positions along the car are recorded (the wheelbase delay)."""
    positions = getattr(model.module, "ROAD_POSITIONS", None)
    return len(model.disturbances) > 1 and bool(positions) and all(positions)


def compare_models(specs, xi=paper.XI_GRID) -> list:
    """The rows of the models named by the user, in their order; :class:`LayoutResult` and :class:`CarResult`.

    Parameters
    ----------
    specs : sequence of :class:`~avabsorber.apps.values.ModelSpec`
        A shipped model without values gives its rows of :func:`compare_layouts`
        (over ``xi``); any other is evaluated at its values: passive, and LQR
        with its weights when it has actuators.  A model of several road
        contacts with recorded positions (``ROAD_POSITIONS``: a half or full
        car) is evaluated as the cars are (:func:`compare_cars`: wheelbase
        delay, independent left and right tracks, exact in the delay).
    """
    W = road_intensity()
    results = []
    for spec in specs:
        if spec.values is None:
            results += compare_layouts(xi, models=(spec.given,))
        elif _several_contacts(spec.model):
            results += _car_at_values(spec.given, spec.model, spec.values, W)
        else:
            results += [_at_values(spec.given, spec.model, spec.values, active, W)
                        for active in ((False, True) if spec.model.m else (False,))]
    return results


def design_values(name: str, active: bool) -> dict:
    """The parameters and weights of a shipped model's design in the comparison (its J-optimal xi).

    The row with the same ``active``; a model compared only active (the
    active suspension) gives that row's values for a passive design too.
    A car's design is its own row's (not its quarter-car view's).
    """
    rows = [r for r in compare_layouts(models=(name,)) if getattr(r, "view", None) != QUARTER_VIEW]
    same = [r for r in rows if r.active == active]
    return dict((same or rows)[0].values)


def _optimum(r: LayoutResult) -> int:
    """Index of the J-optimal design in ``r``'s arrays (0 for one design at given values)."""
    return 0 if r.xi.size == 1 else int(np.argmin(np.abs(r.xi - r.xi_opt)))


def _layouts(results: list) -> list:
    return [r for r in results if isinstance(r, LayoutResult)]


def _cars(results: list) -> list:
    return [r for r in results if isinstance(r, CarResult)]


def table(results: list) -> list:
    """Rows of the quarter-car layouts at each one's J-optimal xi (NaN where a layout has no such output).

    Each column reads the output of a role (``Model.output_roles``), never a
    name: acceleration and a_w the body's comfort acceleration, driver the
    driver's (``figures._quarter_accelerations``), tyre the first road_holding
    output, stroke the first travel output (the suspension's, listed before
    an absorber's in the shipped layouts), force the first control_effort.

    The :class:`CarResult` rows of ``results`` are left to :func:`car_table`.
    """
    rows = []
    for r in _layouts(results):
        i = _optimum(r)
        get = lambda o: float(r.rms[o][i]) if o in r.rms else float("nan")
        from .figures import _quarter_accelerations  # figures draws by the same rule

        body, driver = _quarter_accelerations(r)
        first = lambda role: next((o for o in r.rms if r.roles.get(o) == role), None)  # noqa: E731
        rows.append({
            "layout": r.label, "model": r.model, "added_mass_kg": r.added_mass, "xi_opt": r.xi_opt,
            "J_per_unit_W": float(r.J[i]), "rms_acceleration": get(body),
            "rms_driver_acceleration": get(driver), "rms_tyre_deflection": get(first("road_holding")),
            "rms_suspension_stroke": get(first("travel")), "rms_force": get(first("control_effort")),
            "aw_sprung_acceleration": r.a_w.get(body, float("nan")),
            "aw_driver_acceleration": r.a_w.get(driver, float("nan")),
            **{f"aw_{o}": v for o, v in r.a_w.items()},
            **{f"param_{k}": v for k, v in r.extra.items()},
        })
    return rows


# (row key, column heading, format); lengths in mm (see _SCALE).
_COLUMNS = (("layout", "layout", "{}"), ("added_mass_kg", "added kg", "{:.1f}"), ("xi_opt", "xi_opt", "{:.3f}"),
            ("J_per_unit_W", "J / W", "{:.4g}"), ("rms_acceleration", "acc m/s^2", "{:.3f}"),
            ("rms_driver_acceleration", "driver m/s^2", "{:.3f}"),
            ("aw_sprung_acceleration", "a_w Wk m/s^2", "{:.3f}"), ("aw_driver_acceleration", "a_w driver", "{:.3f}"),
            ("rms_tyre_deflection", "tyre mm", "{:.2f}"), ("rms_suspension_stroke", "stroke mm", "{:.2f}"),
            ("rms_force", "force N", "{:.1f}"))
_SCALE = {"rms_tyre_deflection": 1e3, "rms_suspension_stroke": 1e3}


def _cell(row: dict, key: str, fmt: str, scale: dict = _SCALE) -> str:
    value = row[key]
    if isinstance(value, float):
        if value != value:  # NaN: the layout has no such output
            return "-"
        value *= scale.get(key, 1.0)
    return fmt.format(value)


def _quarter_markdown_table(results: list) -> str:
    lines = ["| " + " | ".join(h for _, h, _ in _COLUMNS) + " |", "|" + "---|" * len(_COLUMNS)]
    lines += ["| " + " | ".join(_cell(r, k, f) for k, _, f in _COLUMNS) + " |" for r in table(results)]
    return "\n".join(lines)


def _corner_tokens(end: str) -> set:
    return {"front", "fl", "fr"} if end == "front" else {"rear", "rl", "rr"}


def _worst(r: CarResult, kind: str, end: str | None = None) -> float:
    """The largest r.m.s. over the outputs of one kind (at one axle): the worse side of a full car.

    ``kind``: "tyre" (the road_holding outputs), "force" (control_effort),
    "stroke" (travel outputs, not the absorber's) or "absorber" (travel
    outputs named absorber stroke); an output belongs to an axle by a name
    part front/fl/fr or rear/rl/rr.  NaN where the model has no such output.
    Roles cannot tell a suspension's travel from an absorber's, nor an axle,
    so those two still read the name.
    """
    role = {"tyre": "road_holding", "force": "control_effort", "stroke": "travel", "absorber": "travel"}[kind]
    values = []
    for name, value in r.rms.items():
        parts = set(name.split("_"))
        if r.roles.get(name) != role:
            continue
        if kind == "stroke" and "absorber" in parts or kind == "absorber" and "absorber" not in parts:
            continue
        if end is not None and not parts & _corner_tokens(end):
            continue
        values.append(value)
    return max(values) if values else float("nan")


def car_table(results: list) -> list:
    """Rows of the section "half and full cars" (the :class:`CarResult` of ``results``); NaN for no output.

    Front and rear values are the larger of left and right on a full car;
    ``rms`` and ``a_w`` hold every output's value.
    """
    rows = []
    for r in _cars(results):
        get = lambda o: r.rms.get(o, float("nan"))
        rows.append({
            "layout": r.label, "model": r.model, "view": r.view, "active": r.active, "J_per_unit_W": r.J,
            "rms_heave_acceleration": get("heave_acceleration"), "rms_pitch_acceleration": get("pitch_acceleration"),
            "rms_roll_acceleration": get("roll_acceleration"), "rms_seat_acceleration": get("seat_acceleration"),
            "aw_seat_acceleration": r.a_w.get("seat_acceleration", float("nan")),
            "aw_heave_acceleration": r.a_w.get("heave_acceleration", float("nan")),
            "rms_tyre_front": _worst(r, "tyre", "front"), "rms_tyre_rear": _worst(r, "tyre", "rear"),
            "rms_stroke_front": _worst(r, "stroke", "front"), "rms_stroke_rear": _worst(r, "stroke", "rear"),
            "rms_absorber_stroke": _worst(r, "absorber"), "rms_force": _worst(r, "force"),
            "rms": dict(r.rms), "a_w": dict(r.a_w), "values": dict(r.values),
        })
    return rows


_CAR_COLUMNS = (("layout", "layout", "{}"), ("J_per_unit_W", "J / W", "{:.5g}"),
                ("rms_heave_acceleration", "heave m/s^2", "{:.3f}"), ("rms_pitch_acceleration", "pitch rad/s^2", "{:.3f}"),
                ("rms_roll_acceleration", "roll rad/s^2", "{:.3f}"), ("rms_seat_acceleration", "seat m/s^2", "{:.3f}"),
                ("aw_seat_acceleration", "a_w seat", "{:.3f}"), ("aw_heave_acceleration", "a_w heave", "{:.3f}"),
                ("rms_tyre_front", "tyre f mm", "{:.2f}"), ("rms_tyre_rear", "tyre r mm", "{:.2f}"),
                ("rms_stroke_front", "stroke f mm", "{:.2f}"), ("rms_stroke_rear", "stroke r mm", "{:.2f}"),
                ("rms_absorber_stroke", "absorber mm", "{:.2f}"), ("rms_force", "force N", "{:.1f}"))
_CAR_SCALE = {k: 1e3 for k in ("rms_tyre_front", "rms_tyre_rear", "rms_stroke_front", "rms_stroke_rear",
                               "rms_absorber_stroke")}


def _car_markdown_table(results: list) -> str:
    lines = ["| " + " | ".join(h for _, h, _ in _CAR_COLUMNS) + " |", "|" + "---|" * len(_CAR_COLUMNS)]
    lines += ["| " + " | ".join(_cell(r, k, f, _CAR_SCALE) for k, _, f in _CAR_COLUMNS) + " |"
              for r in car_table(results)]
    return "\n".join(lines)


def markdown_table(results: list) -> str:
    """The comparison as markdown: the quarter-car layouts at their J-optimal xi, then the cars (if any)."""
    parts = []
    if _layouts(results):
        parts.append(_quarter_markdown_table(results))
    if _cars(results):
        parts.append("Half and full cars (wheelbase delay, independent left and right tracks, exact):\n\n"
                     + _car_markdown_table(results))
    return "\n\n".join(parts)


def _sci(x: float) -> str:
    """5e4, 1e-5: a weight as the paper prints it, without the exponent's padding."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{float(mantissa):g}e{int(exponent)}"


def _cars_intro() -> str:
    c, V = cars.FULL_CAR, paper.ROAD["V"]
    L = c["a"] + c["b"]
    return (f"The car of {cars.CITATION} (ms = {c['ms']:g} kg, Iy = {c['Iy']:g} kg m^2, Ix = {c['Ix']:g} kg m^2, "
            f"a = {c['a']:g} m, b = {c['b']:g} m; the half car is its left side, ms/2 and Iy/2), at its "
            f"published dampers, on the same road: W per track, the rear wheels tau = L / V = "
            f"{L / V:.4f} s behind the front ones (L = {L:.3f} m at {V:g} m/s), left and right tracks "
            "independent (intensity W I); the full car's road is shaped with a cut-off of "
            f"{cars.ROAD_CUTOFF_WAVENUMBER:g} cycle/m (w0 = {cars.road_cutoff(V):.3f} rad/s at {V:g} m/s). "
            "Every value is exact in the delay (closed-form delayed covariance, no Pade states). "
            f"Absorbers: {cars.ABSORBER_MASS_RATIO:.0%} of each corner's sprung mass, tuned by Den Hartog to the "
            "corner's body mode; active ones by the LQR of the model's cost (its gain ignores the delay). "
            f"J: the paper's weights, rho0 = {PITCH_WEIGHT:g} m^2 on pitch and roll accelerations, per unit W. "
            "Quarter-car view: the half car's front and rear corners as two independent quarter cars "
            "(sprung masses ms b / L and ms a / L; the half car exactly at dynamic index Iy / (ms a b) = 1, "
            f"this car's is {c['Iy'] / (c['ms'] * c['a'] * c['b']):.3f}), its seat acceleration heave + ld pitch; "
            "its J is the sum of its quarter cars' costs (no pitch term), comparable only within the view. "
            "Front and rear: the larger of left and right; absorber stroke and force: the largest corner.")


def markdown(results: list) -> str:
    """``compare_layouts.md``: what was compared, the tables and the figures."""
    from .figures import CARS_FIGURE, COMPARISON_FIGURE

    w = paper.WEIGHTS_ACTIVE
    intro = (f"Class {paper.ROAD['road_class']} road at {paper.ROAD['V']:g} m/s (W = 2 pi Gr V), the paper's "
             f"weights (rho1 = {_sci(w['rho1'])}, rho2 = {_sci(w['rho2'])}, rho3 = {_sci(w['rho3'])} for active "
             "designs), each layout at the damping ratio that minimises its J. "
             f"Absorbers add ms/{1 / paper.ABSORBER_MASS_RATIO:g} and are tuned by Den Hartog's rule on the mode "
             "they target; the seat model keeps the total sprung mass; the inerter's inertance minimises J. "
             "a_w: ISO 2631-1 Wk-weighted r.m.s. acceleration (exact, H2 of the loop with the filter in series). "
             "Rows 'at given values' are single designs at the values of the --values file (no xi sweep).")
    lines = ["# Layouts compared on equal terms", "", intro, ""]
    if _layouts(results):
        lines += [_quarter_markdown_table(results), "", f"![comparison]({COMPARISON_FIGURE})", ""]
    if _cars(results):
        lines += ["## Half and full cars", "", _cars_intro(), "", _car_markdown_table(results), "",
                  f"![half and full cars]({CARS_FIGURE})", ""]
    return "\n".join(lines)


def write_comparison(results: list, out) -> list:
    """Write OUTPUT_FILES into ``out``; their paths.

    The two figures, the markdown, and ``{"rows": table(results), "cars":
    car_table(results)}`` as strict JSON: no NaN, a layout without an output
    has ``null`` there (:mod:`.strict_json`).  Both figures are always
    written (one without rows says so), so that a folder never keeps a
    figure of an earlier comparison beside the tables of this one.
    """
    from pathlib import Path

    from .figures import write_cars_figure, write_comparison_figure
    from .strict_json import dumps

    out = Path(out)
    cars = car_table(results)
    figures = [write_comparison_figure(results, out), write_cars_figure(cars, out)]
    (out / "compare_layouts.md").write_text(markdown(results), encoding="utf-8")
    (out / "compare_layouts.json").write_text(dumps({"rows": table(results), "cars": cars}), encoding="utf-8")
    return [*figures, out / "compare_layouts.md", out / "compare_layouts.json"]
