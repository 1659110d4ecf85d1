"""A reading of the paper: one choice at each point its text leaves open.

The paper states its parameters, but not everything a computation needs or
not unambiguously: which output each printed weight multiplies, how the
percentages of Section 4.1 compare J, the damping of the conventional car,
the absorber's tuning and mass, the standard active suspension's controller,
the statistic and time step of the time domain, and the road intensity.  A
:class:`Reading` fixes one option of each (:data:`.data.READING_OPTIONS`,
each justified by a sentence of the paper or a convention of the cited
literature) and the three weights; ``Reading()`` is the stated reading, the
one the reproduction reports first.  :func:`.compute.compute` computes every
claim under any reading.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

import numpy as np

from . import data as paper

__all__ = ["Reading", "STATED", "DT", "parameters", "road_hold", "intensity"]

DT = 1e-3  # s, the simulation step of every reading

DIMENSIONS = tuple(paper.READING_OPTIONS)


@dataclass(frozen=True)
class Reading:
    """One reading of the paper: the printed weights as read, and an option of every open point.

    ``rho1``, ``rho2``, ``rho3`` are the weights of eq. (12) as printed for
    the active absorber (the passive absorber's rho3 is 0); ``mapping`` says
    which output each of rho1, rho2 multiplies.  The other fields take the
    keys of :data:`.data.READING_OPTIONS`; their defaults are the stated
    reading.
    """

    rho1: float = paper.WEIGHTS_ACTIVE["rho1"]
    rho2: float = paper.WEIGHTS_ACTIVE["rho2"]
    rho3: float = paper.WEIGHTS_ACTIVE["rho3"]
    mapping: str = "stated"
    comparison: str = "whole"
    conventional: str = "copt"
    tuning: str = "eq17"
    absorber_mass: str = "sprung"
    active_suspension: str = "absorber_weights"
    time_domain: str = "stationary"
    intensity: str = "2piGrV"

    def __post_init__(self):
        for name in ("rho1", "rho2", "rho3"):
            value = getattr(self, name)
            bound = "nonnegative" if name == "rho3" else "positive"
            try:  # numpy numbers included; bools and text are no weights
                number = float(value) if isinstance(value, numbers.Real) and not isinstance(
                    value, (bool, np.bool_)) else math.nan
            except OverflowError:
                number = math.inf
            if not math.isfinite(number) or number < 0 or (name != "rho3" and number == 0):
                raise ValueError(f"Reading: {name} must be a finite {bound} number; got {value!r}")
            object.__setattr__(self, name, number + 0.0)  # -0.0 is 0
        for dimension in DIMENSIONS:
            paper.option(dimension, getattr(self, dimension))  # names the allowed keys

    def options(self) -> dict:
        """dimension -> the option key of this reading."""
        return {d: getattr(self, d) for d in DIMENSIONS}

    def changes(self) -> dict:
        """The fields that differ from the stated reading: name -> value."""
        return {f.name: getattr(self, f.name) for f in fields(self) if getattr(self, f.name) != f.default}

    def contradictions(self) -> list:
        """The stated facts this reading contradicts (empty for an admissible reading)."""
        return [f"{d} = {k}: contradicts {paper.option(d, k).contradicts}" for d, k in self.options().items()
                if paper.option(d, k).contradicts]

    def artefacts(self) -> list:
        """The numerical settings this reading's numbers hang on (empty for none): never a headline."""
        return [f"{d} = {k}: {paper.option(d, k).artefact}" for d, k in self.options().items()
                if paper.option(d, k).artefact]

    def admissible(self) -> bool:
        """No contradiction of a stated fact and no numerical artefact: a reading that may be the best."""
        return not self.contradictions() and not self.artefacts()

    def weights(self) -> tuple:
        """(passive, active) weights of the model's eq. (12): rho1 on the stroke, rho2 on the tyre."""
        stroke, tyre = (self.rho1, self.rho2) if self.mapping == "stated" else (self.rho2, self.rho1)
        return {"rho1": stroke, "rho2": tyre, "rho3": 0.0}, {"rho1": stroke, "rho2": tyre, "rho3": self.rho3}

    def describe(self) -> str:
        """One line: 'stated' or the changed fields."""
        changes = self.changes()
        if not changes:
            return "stated"
        return ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in changes.items())

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


STATED = Reading()


def _warburton(ms: float, md: float, k: float) -> tuple:
    """Warburton's optimum (kd, cd) for white-noise excitation of the primary mass ms on k."""
    mu = md / ms
    f = math.sqrt(1 + mu / 2) / (1 + mu)
    zeta = math.sqrt(mu * (1 + 3 * mu / 4) / (4 * (1 + mu) * (1 + mu / 2)))
    wd = f * math.sqrt(k / ms)
    return md * wd ** 2, 2 * zeta * md * wd


def parameters(reading: Reading = STATED) -> dict:
    """Table 1 with the reading's absorber mass and tuning: the parameters every design shares."""
    from ...vehicle.designs.tuning import den_hartog

    p = paper.reference_parameters()
    if reading.absorber_mass == "sprung" and reading.tuning == "eq17":
        return p
    ms, mn, k = p["ms"], p["mn"], p["k"]
    md = paper.ABSORBER_MASS_RATIO * (ms if reading.absorber_mass == "sprung" else ms + mn)
    if reading.tuning == "warburton":
        kd, cd = _warburton(ms, md, k)
    else:  # eq. (17); its radical read as sqrt(3)/2 instead of sqrt(3/2) scales cd by 1/sqrt(2)
        kd, cd = (float(v) for v in den_hartog(ms, md, k))
        cd *= 1.0 if reading.tuning == "eq17" else (math.sqrt(3) / 2) / math.sqrt(1.5)
    return p | {"md": md, "kd": kd, "cd": cd}


def road_hold(reading: Reading = STATED) -> int:
    """Simulation steps of DT each road sample is held: 1, or one sample per metre (1/V / DT)."""
    return int(round(1.0 / paper.ROAD["V"] / DT)) if reading.time_domain == "per_metre" else 1


def intensity(reading: Reading = STATED) -> float:
    """The two-sided intensity W [m^2/s] of the road velocity under the reading's convention."""
    from ...vehicle import road

    cls, V = paper.ROAD["road_class"], paper.ROAD["V"]
    W = float(road.paper_intensity(cls, V))  # 2 pi Gr V
    if reading.intensity == "GrV":
        return W / (2 * math.pi)
    if reading.intensity == "iso":
        return float(road.iso_intensity(cls, V))
    if reading.intensity == "sample_variance":
        return W * road_hold(reading) * DT
    return W
