"""Parts every shipped layout shares: the paper's quarter car and its cost.

The reference quarter car of Reina and Delle Rose (2016), Table 1: sprung mass
s on the unsprung mass n through k and c, and n on the road through the tyre
spring kp; the performance outputs of Section 2; the cost of eq. (12).

Every quarter car also has the limits of a real suspension (``LIMITS``, with
their documented ``DEFAULTS``): bump and rebound stops between the sprung and
the unsprung mass and the unilateral tyre; the active layouts add their
actuator's limits, stroke stops and semi-active damper (:func:`actuator_limits`).
"""

from avabsorber.derive.layout import (
    Acceleration, ActuatorLimit, Body, Contact, Damper, Deflection, Road, SemiActive, Spring, Stop,
)

__all__ = ["BODIES", "ROADS", "ELEMENTS", "OUTPUTS", "COST", "COST_ACTIVE", "LIMITS", "DEFAULTS",
           "actuator_limits", "ABSORBER_LIMITS"]

BODIES = (
    Body("s", mass="ms", hangs_from="k", description="sprung mass"),
    Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
)
ROADS = (Road("road"),)
ELEMENTS = (
    Spring("k", "s", "n", stiffness="k"),
    Damper("c", "s", "n", damping="c"),
    Spring("kp", "n", "road", stiffness="kp"),
)
OUTPUTS = (
    Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
    Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
    Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
)
# eq. (12): zs''^2 + rho1 (zs - zn)^2 + rho2 (zn - h)^2 [+ rho3 u^2]
COST = (("sprung_acceleration", 1), ("suspension_stroke", "rho1"), ("tyre_deflection", "rho2"))
COST_ACTIVE = COST + (("actuator_force", "rho3"),)

# Gaps are measured from the static equilibrium (the design ride height).
LIMITS = (
    Stop("bump_stop", "s", "n", gap="gap_bump", stiffness="k_bump", side="bump", progression="k3_bump"),
    Stop("rebound_stop", "s", "n", gap="gap_rebound", stiffness="k_rebound", side="rebound"),
    Contact("kp"),  # the tyre pushes only: it lifts off when its static load is used up
)
DEFAULTS = {
    # 8 cm of bump travel and 10 cm of rebound travel from the static ride height: the usual
    # passenger-car range (the paper's r.m.s. strokes are a few cm, so the stops are rarely met).
    "gap_bump": 0.08,
    "gap_rebound": 0.10,
    # A rubber stop about 9 times the suspension spring (k = 27625 N/m), progressive: its cubic term
    # equals the linear one at a penetration of sqrt(k_bump/k3_bump) = 3.2 cm.
    "k_bump": 2.5e5,
    "k3_bump": 2.5e8,
    "k_rebound": 2.5e5,
}


def actuator_limits(actuator: str, body: str, on: str, damper: str, stop_stiffness: float,
                    c_min: float, c_max: float, prefix: str = "", stops: bool = True, range_names: tuple = ()) -> tuple:
    """``(limits, defaults)`` of an actuator between ``body`` and ``on`` in parallel with ``damper``.

    Stroke stops of the body on ``on`` at +-0.08 m (the paper's own ~8 cm peak
    absorber stroke, claim C10, taken as the stroke the hardware allows) of
    stiffness ``stop_stiffness``; the actuator's force limit 1500 N (about a
    third of a corner's sprung weight, 4.5 kN, and the peak force of the
    electromagnetic linear actuators of active-suspension studies, 1-2 kN)
    and a 10 ms first-order lag (a 16 Hz bandwidth, above the wheel hop near
    10 Hz); the semi-active damper between ``c_min`` and ``c_max``.
    Symbols are ``<prefix>gap_stroke`` etc., so that several corners share them.  Without ``stops``
    (an actuator across the suspension, whose travel the suspension's stops limit) no stroke stops.
    ``range_names`` names the damping range's symbols (default ``<damper>_min``, ``<damper>_max``).
    """
    low, high = range_names or (f"{prefix}{damper}_min", f"{prefix}{damper}_max")
    limits = (
        Stop(f"{body}_stroke_bump", body, on, gap=f"{prefix}gap_stroke", stiffness=f"{prefix}k_stroke", side="bump"),
        Stop(f"{body}_stroke_rebound", body, on, gap=f"{prefix}gap_stroke", stiffness=f"{prefix}k_stroke",
             side="rebound"),
        ActuatorLimit(actuator, force=f"{prefix}u_max", time_constant=f"{prefix}tau_u"),
        SemiActive(actuator, damper, c_min=low, c_max=high),
    )
    defaults = {f"{prefix}gap_stroke": 0.08, f"{prefix}k_stroke": stop_stiffness, f"{prefix}u_max": 1500.0,
                f"{prefix}tau_u": 0.01, low: c_min, high: c_max}
    if not stops:
        limits = limits[2:]
        defaults = {k: v for k, v in defaults.items() if k not in (f"{prefix}gap_stroke", f"{prefix}k_stroke")}
    return limits, defaults


# The paper's absorber (md = 22.725 kg on kd = 1272.3 N/m, cd = 95.2 N*s/m near its optimum): stroke
# stops about 10 kd stiff; the semi-active damper from 0.1 cd to its critical damping 2 sqrt(kd md) = 340.
ABSORBER_LIMITS = actuator_limits("u", "d", "s", "cd", stop_stiffness=1.3e4, c_min=10.0, c_max=340.0)
