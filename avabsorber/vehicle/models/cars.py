"""Nominal parameters of the half and full cars, as runtime data (no SymPy, no derive).

Full car: the passenger-car ride model of Ikenaga, S., Lewis, F. L.,
Campos, J. and Davis, L. (2000) "Active suspension control of ground vehicle
based on a full-vehicle model", Proc. American Control Conference 2000,
pp. 4019-4024, a commonly used 7-DOF benchmark: sprung mass, pitch and roll
inertia, unsprung masses, suspension and tyre rates, dampers and the
centre-of-mass distances to the axles.  Half track widths are per side.
The values were transcribed from the paper's parameter table as it is
commonly reproduced; they could not be checked against a copy of the
paper itself.  A public implementation of the same car's half model
(junhyukch7/Semi-Active-Suspension, half_car_parameter.m) lists the same
spring, damper and tyre rates, pitch inertia and front unsprung mass, and a
rear unsprung mass of 35.5 kg, taken here; the axle distances, the roll
inertia and the track were not corroborated.  Read the set as a
representative passenger car, not as a reproduction target.  The driver's
seat position ``ld``, ``wd`` and the absorber tuning are this project's choices (not in the
paper): absorbers of 5 % of the corner's sprung mass, tuned by Den Hartog
(eq. 17 of Reina and Delle Rose 2016, written with the mass ratio
mu = md / m),

    omega_d = sqrt(k / m) / (1 + mu),   zeta_d = sqrt(3 mu / (8 (1 + mu)^3)),
    kd = md omega_d^2,                   cd = 2 zeta_d md omega_d,

on the corner's quarter-car body mode (m = the corner's share of the sprung
mass, k its suspension stiffness), and a road cut-off of
:data:`ROAD_CUTOFF_WAVENUMBER` = 0.01 cycle/m, which is ``w0`` = 2 pi 0.01 V
at the speed V (:func:`road_cutoff`; ``FULL_CAR["w0"]`` holds it at 20 m/s).

Half car: the same car's left half, ``ms/2`` and ``Iy/2`` on one front and
one rear corner.

This is the one record of these values: the runtime (the comparison, the
tests, notebook 04) reads them here, and the layouts of ``derive`` are
symbolic and need none.
"""

from __future__ import annotations

import math

__all__ = ["CITATION", "FULL_CAR", "HALF_CAR", "ABSORBERS", "ABSORBER_MASS_RATIO", "ROAD_CUTOFF_WAVENUMBER",
           "road_cutoff"]

CITATION = (
    "Ikenaga, S., Lewis, F. L., Campos, J. and Davis, L. (2000) 'Active suspension control of "
    "ground vehicle based on a full-vehicle model', Proc. American Control Conference, 4019-4024"
)

# Absorber mass per corner over the corner's sprung mass (the paper's ms/20).
ABSORBER_MASS_RATIO = 0.05
# Low-frequency cut-off of the shaped road (h' = -w0 h + d) as a spatial frequency [cycle/m].
ROAD_CUTOFF_WAVENUMBER = 0.01


def road_cutoff(V: float) -> float:
    """w0 = 2 pi n0 V [rad/s]: the road cut-off n0 = :data:`ROAD_CUTOFF_WAVENUMBER` seen at speed V [m/s]."""
    if isinstance(V, bool) or not isinstance(V, (int, float)) or not math.isfinite(V) or V <= 0:
        raise ValueError(f"V (vehicle speed, m/s) must be a finite positive number; got {V!r}")
    return 2 * math.pi * ROAD_CUTOFF_WAVENUMBER * float(V)


FULL_CAR = {
    "ms": 1460.0,     # sprung mass [kg]
    "Iy": 2460.0,     # pitch inertia [kg*m^2]
    "Ix": 460.0,      # roll inertia [kg*m^2]
    "a": 1.011,       # centre of mass to front axle [m]
    "b": 1.803,       # centre of mass to rear axle [m]
    "wf": 0.761,      # half track, front [m]
    "wr": 0.761,      # half track, rear [m]
    "ld": 0.3,        # driver's seat ahead of the centre of mass [m] (this project's choice)
    "wd": 0.37,       # driver's seat left of the centre line [m] (this project's choice)
    "mnf": 40.0,      # unsprung mass per front wheel [kg]
    "mnr": 35.5,      # unsprung mass per rear wheel [kg]
    "kf": 19960.0,    # suspension stiffness per front corner [N/m]
    "kr": 17500.0,    # suspension stiffness per rear corner [N/m]
    "cf": 1290.0,     # suspension damping per front corner [N*s/m]
    "cr": 1620.0,     # suspension damping per rear corner [N*s/m]
    "ktf": 175500.0,  # tyre stiffness per front wheel [N/m]
    "ktr": 175500.0,  # tyre stiffness per rear wheel [N/m]
    "w0": 2 * math.pi * 0.01 * 20.0,  # road cut-off [rad/s]: 0.01 cycle/m at 20 m/s
}

HALF_CAR = {k: v for k, v in FULL_CAR.items() if k not in ("Ix", "wf", "wr", "wd", "w0")}
HALF_CAR.update(ms=FULL_CAR["ms"] / 2, Iy=FULL_CAR["Iy"] / 2)


def _den_hartog(corner_mass: float, stiffness: float, ratio: float = ABSORBER_MASS_RATIO) -> dict:
    """Den Hartog's tuning of an absorber of mass ``ratio * corner_mass`` (md, kd, cd); see the module."""
    md = ratio * corner_mass
    omega = math.sqrt(stiffness / corner_mass) / (1 + ratio)
    zeta = math.sqrt(3 * ratio / (8 * (1 + ratio) ** 3))
    return {"md": md, "kd": md * omega**2, "cd": 2 * zeta * md * omega}


def _absorbers() -> dict:
    L = FULL_CAR["a"] + FULL_CAR["b"]
    # a corner's share of the sprung mass: the front axle carries b / L of it, split left and right
    front = _den_hartog(FULL_CAR["ms"] * FULL_CAR["b"] / L / 2, FULL_CAR["kf"])
    rear = _den_hartog(FULL_CAR["ms"] * FULL_CAR["a"] / L / 2, FULL_CAR["kr"])
    return {"mdf": front["md"], "kdf": front["kd"], "cdf": front["cd"],
            "mdr": rear["md"], "kdr": rear["kd"], "cdr": rear["cd"]}


# Absorber per corner (full car) or per axle of the half car (one side).
ABSORBERS = _absorbers()
