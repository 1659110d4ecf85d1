"""Designs of a model, one entry point: :func:`design` returns a :class:`~avabsorber.vehicle.loop.closed_loop.ClosedLoop`.

``control`` chooses the controller, with one vocabulary across the library
(design, sweep, optimise, gradients, Pareto fronts and the command line):

- ``"passive"``: u = 0 (the passive absorber, or a conventional suspension);
- ``"lqr"``: u = -G x with the LQR gain of the cost (eqs. 12-16);
- ``"lqg"``: the LQR gain on a Kalman estimate from named ``sensors``
  (:mod:`~avabsorber.vehicle.designs.lqg`);
- ``"shaped"``: the LQR of the plant with an ISO 2631-1 weighting filter in
  series with an acceleration, whose weighted value replaces it in the cost
  (:mod:`.shaped`);
- ``"preview"``: the LQR of the plant with Pade states of the wheelbase
  delay, which feeds the front road forward to the rear (:mod:`.preview`, :mod:`.pade`);
- ``"skyhook"``, ``"groundhook"``, ``"hybrid"``, ``"clipped_optimal"``:
  semi-active laws on an actuator in parallel with a damper, each as its
  ideal two-sided linear law (the clipping to the damper's set is the
  nonlinear simulation's; :mod:`.semi_active`).

Each runs on a one-road model or on several road contacts tied by the
wheelbase delay (``speed=``, from the model's road positions, or
``tracks=``); every measure of the resulting loop uses the exact delay.
The cost's weights are the model's (rho1, rho2, rho3 by keyword), changed or
extended per output by ``weights={output: weight}`` (:mod:`~avabsorber.vehicle.models.plant`).

Per-member outcomes: ``errors="raise"`` (the default) raises naming the
batch indices of the designs that fail; ``errors="nan"`` returns NaN for
them, their indices and reasons in the loop's ``outcome``, with one
:class:`~avabsorber.numerics.outcome.BatchMemberWarning`.  An LQR design
fails where (A, B2) is not stabilisable or the Riccati equation has no
stabilising solution; any design fails for covariance, r.m.s. and J where its
closed-loop A is not Hurwitz (a passive design with undamped modes).
"""

from __future__ import annotations

from typing import Mapping

from ...numerics._checks import _real_option
from ...numerics.outcome import _check_errors, _warn
from ..loop.closed_loop import CONTROLS, ClosedLoop, _deprecated
from ..models.model import load_model
from ..models.plant import plant
from ..roads.tracks import RoadTracks
from .lqg import _lqg
from .preview import _preview
from .semi_active import LAWS, _law_arguments, _semi_active
from .shaped import _shaped
from .state_feedback import _control, _road_tracks, _state_feedback

__all__ = ["CONTROLS", "ClosedLoop", "design", "passive_design", "lqr_design"]


def design(model, control: str = "passive", *, tracks: RoadTracks | None = None, speed=None,
           order: int | None = None, sensors: Mapping | None = None, W=None, weighting=None,
           output: str | None = None, weights: Mapping | None = None, errors: str = "raise",
           rtol: float = 1e-10, **values) -> ClosedLoop:
    """A closed loop of the model: passive, LQR, LQG, frequency-shaped or preview (see the module).

    Parameters
    ----------
    model : str, path or Model
    control : {"passive", "lqr", "lqg", "shaped", "preview", "skyhook", "groundhook", "hybrid", "clipped_optimal"}
    tracks : RoadTracks, optional
        The tie of the model's road contacts to road tracks with their delays
        (:func:`~avabsorber.vehicle.tracks.wheelbase`); by default each
        contact is its own road, none delayed.
    speed : float or array_like, optional
        Speed [m/s]: the delays from the model's recorded road positions
        (:func:`~avabsorber.vehicle.tracks.model_tracks`); the loop keeps it,
        so that ``road=("iso", "C")`` needs no V.
    order : int, optional
        Pade order of the delay inside the synthesis, needed by ``"preview"``
        and by ``"lqg"`` on delayed roads (1 to 16); never used by a measure.
    sensors : mapping {output or state name: noise intensity}, for ``"lqg"``
        The measured outputs or states with the two-sided intensity of their
        white noise [unit^2 s].
    W : float, array_like or IntensityMatrix, for ``"lqg"``
        The road intensity the filter is designed for [m^2/s].
    weighting, output : for ``"shaped"`` only
        The ISO 2631-1 weighting ("Wk" by default) and the acceleration it
        weights (the model's comfort acceleration by default).
    weights : mapping {output name: weight}, optional
        Output weights of J that replace or add to the model's (Q, N, R then
        from C, D and the weights, eq. 14).
    errors : {"raise", "nan"}
    rtol : float
        Accepted relative residual of the Riccati equations.
    **values
        Every parameter of the model and its cost weights (rho1, ...; all or
        none: a passive design for r.m.s. needs none).  They broadcast
        (numpy rules) to the batch shape S.  The semi-active controls take
        their law's keywords here too (:mod:`.semi_active`): ``actuator``,
        ``damper``, ``target``, ``c_sky`` and ``c_ground`` [N s/m] (skyhook,
        groundhook, hybrid), ``alpha`` (hybrid, in [0, 1]); e.g.
        ``design("absorber", "skyhook", c_sky=2e3, **values)``.

    Returns
    -------
    ClosedLoop
    """
    control = _control(control)
    errors = _check_errors(errors)
    rtol = _real_option("rtol", rtol)
    model = load_model(model)
    values = dict(values)
    law = _law_arguments(control, values)
    if control != "passive" and model.m == 0:
        raise ValueError(f"{model.name}: the model has no actuator (CONTROLS is empty); control={control!r} "
                         "needs one (use control='passive')")
    p = plant(model, values, weights)
    tracks, speed = _road_tracks(model, tracks, speed, values)
    delayed = bool((tracks.delay > 0).any())
    if control != "lqg" and (sensors is not None or W is not None):
        raise TypeError(f"design: sensors= and W= are for control='lqg', not {control!r}")
    if control != "shaped" and (output is not None or weighting is not None):
        raise TypeError(f"design: output= and weighting= are for control='shaped' (the acceleration its cost "
                        f"weighs), not {control!r}")
    if control == "preview" or (control == "lqg" and delayed):
        if order is None:
            raise TypeError(f"design: control={control!r} on delayed roads needs order= (the Pade order of the "
                            "delay inside the synthesis, e.g. 4)")
        if not delayed:
            raise ValueError("design: control='preview' needs delayed road contacts (speed= or tracks= with a "
                             "positive delay): without a delay there is nothing to preview")
    elif order is not None:
        raise TypeError(f"design: order= is the Pade order of a synthesis that needs one ('preview', or 'lqg' "
                        f"on delayed roads); control={control!r} uses the exact delay and no Pade states")
    if control in ("passive", "lqr"):
        loop = _state_feedback(p, control, tracks, errors, rtol, speed)
    elif control == "lqg":
        if sensors is None or W is None:
            raise TypeError("design: control='lqg' needs sensors= {name: noise intensity} and W= (the road "
                            "intensity the filter is designed for)")
        loop = _lqg(p, sensors, W, tracks, order, errors, rtol, speed)
    elif control in LAWS:
        loop = _semi_active(p, control, law, tracks, errors, rtol, speed)
    elif control == "shaped":
        loop = _shaped(p, output, "Wk" if weighting is None else weighting, tracks, errors, rtol, speed)
    else:
        loop = _preview(p, tracks, order, errors, rtol, speed)
    if errors == "nan":
        _warn("design", loop.outcome)
    return loop


# --------------------------------------------------------------------------- names kept for one release


def passive_design(model, *, errors: str = "raise", **values) -> ClosedLoop:
    """Deprecated: ``design(model, "passive", **values)``."""
    _deprecated("passive_design(model, ...)", 'design(model, "passive", ...)')
    return design(model, "passive", errors=errors, **values)


def lqr_design(model, *, errors: str = "raise", rtol: float = 1e-10, **values) -> ClosedLoop:
    """Deprecated: ``design(model, "lqr", **values)``."""
    _deprecated("lqr_design(model, ...)", 'design(model, "lqr", ...)')
    return design(model, "lqr", errors=errors, rtol=rtol, **values)
