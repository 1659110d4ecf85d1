"""Frequency responses and road PSDs of any model's outputs (``avabsorber plot``).

For a design (passive, u = 0, or LQR with the model's weights) with closed
loop x' = A x + B1 d, y = C x, and the road velocity d white with two-sided
intensity W at the chosen road class and speed:

- frequency response per unit road velocity, H(j 2 pi f) = C (j 2 pi f I - A)^-1 B1
  (:func:`~avabsorber.vehicle.frequency.frequency_response`);
- one-sided PSD per Hz of each output, G_y(f) = 2 W |H(j 2 pi f)|^2
  [unit^2/Hz], whose integral over f from 0 to infinity is the output's
  variance (the r.m.s. printed beside it is the exact H2 value,
  :meth:`~avabsorber.vehicle.design.ClosedLoop.rms`).

W is the ISO 8608 intensity of the class, 2 pi^2 n0^2 Gd(n0) V, or the paper's
2 pi Gr V (``intensity="paper"``; :mod:`avabsorber.vehicle.road`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..vehicle import road
from ..vehicle.designs.design import design as _loop_of
from ..vehicle.measures.frequency import frequency_response
from .values import ValuesError

__all__ = ["FREQUENCIES_HZ", "ModelResponse", "model_response", "plot_file_name"]

FREQUENCIES_HZ = np.logspace(-1, 2, 600)  # 0.1 to 100 Hz, as the paper's figures
_INTENSITIES = {"iso": road.iso_intensity, "paper": road.paper_intensity}


@dataclass(frozen=True)
class ModelResponse:
    """What ``avabsorber plot`` draws: per output, H(j 2 pi f) and G_y(f) on a road; the exact r.m.s."""

    model: str
    active: bool
    values: dict
    outputs: tuple
    units: tuple
    f: np.ndarray  # Hz
    H: dict  # output -> complex array (F,), per unit road velocity
    psd: dict  # output -> one-sided PSD [unit^2/Hz] (F,)
    rms: dict  # output -> exact r.m.s. on the road
    road_class: str
    speed: float
    intensity: str
    W: float


def plot_file_name(model_name: str, active: bool) -> str:
    """``plot_<model>_<passive|lqr>.png``."""
    return f"plot_{model_name}_{'lqr' if active else 'passive'}.png"


def _pick_outputs(model, closed_loop, outputs) -> tuple:
    """The outputs asked for (all that are not identically zero by default), refused by name otherwise."""
    zero = {o for i, o in enumerate(model.outputs) if not np.any(closed_loop.C[..., i, :])}
    if outputs is None:
        chosen = tuple(o for o in model.outputs if o not in zero)
    else:
        chosen = tuple(outputs)
        if not chosen or not all(isinstance(o, str) and o for o in chosen):
            raise ValuesError(f"--outputs must name at least one output of {model.name}; got {outputs!r}")
        unknown = [o for o in chosen if o not in model.outputs]
        if unknown:
            raise ValuesError(f"--outputs: {model.name} has no output {', '.join(map(repr, unknown))}; "
                              f"its outputs are {', '.join(model.outputs)}")
        if len(set(chosen)) != len(chosen):
            raise ValuesError(f"--outputs names an output twice: {', '.join(chosen)}")
        dead = [o for o in chosen if o in zero]
        if dead:
            raise ValuesError(f"--outputs: {', '.join(map(repr, dead))} is zero in the passive design (u = 0); "
                              "add --active for the LQR design")
    if not chosen:
        raise ValuesError(f"{model.name}: every output is zero in this design; nothing to plot")
    return chosen


def model_response(model, values: dict, *, outputs=None, road_class: str = "C", speed: float = 25.0,
                   intensity: str = "iso", active: bool = False, f=FREQUENCIES_HZ) -> ModelResponse:
    """The frequency responses and road PSDs of ``outputs`` of one design of ``model`` at ``values``.

    Parameters
    ----------
    model : Model
    values : dict
        Every parameter and weight of the model (floats).
    outputs : sequence of str, optional
        Output names; by default every output that is not zero in the design.
    road_class : str
        ISO 8608 class, ``"A"`` ... ``"H"`` (``"A"`` ... ``"G"`` for the paper's intensity).
    speed : float
        Vehicle speed [m/s], positive.
    intensity : {"iso", "paper"}
        W of the class: ISO 8608's 2 pi^2 n0^2 Gd(n0) V or the paper's 2 pi Gr V.
    active : bool
        The LQR design with the model's weights instead of the passive one.
    f : array_like
        Frequencies [Hz].
    """
    if intensity not in _INTENSITIES:
        raise ValuesError(f"intensity must be one of {', '.join(_INTENSITIES)}; got {intensity!r}")
    if active and model.m == 0:
        raise ValuesError(f"--active: {model.name} has no actuator (CONTROLS is empty); plot it passive")
    W = float(_INTENSITIES[intensity](road_class, speed))
    cl = _loop_of(model, "lqr" if active else "passive", **values)
    chosen = _pick_outputs(model, cl, outputs)
    f = np.asarray(f, dtype=float)
    H_all = frequency_response(cl.A, cl.B1, cl.C, omega=2 * np.pi * f)[..., 0]  # (F, p), per unit h'
    rows = [model.output_index(o) for o in chosen]
    H = {o: H_all[:, i] for o, i in zip(chosen, rows)}
    rms = cl.rms(W=W)
    units = tuple(model.output_units[i] if model.output_units else "?" for i in rows)
    return ModelResponse(model.name, bool(active), dict(values), chosen, units, f, H,
                         {o: 2 * W * np.abs(h) ** 2 for o, h in H.items()}, {o: float(rms[o]) for o in chosen},
                         road_class.upper(), float(speed), intensity, W)
