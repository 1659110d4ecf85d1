"""Parts the half and full cars share: corners, absorbers and their outputs and cost.

Body points are named by corner (``front``/``rear`` on the half car,
``fl``, ``fr``, ``rl``, ``rr`` on the full car).  Each corner has an unsprung
mass on its tyre spring over its own road node, and the suspension spring
and damper between the body point and the wheel; an absorber corner adds the
paper's absorber (Reina and Delle Rose 2016, Figure 1) at the body point.
Parameter values: :mod:`avabsorber.vehicle.cars`.

Each corner has the limits of a real suspension with documented defaults
(``CORNER_DEFAULTS``, shared by all corners): bump and rebound stops between the body
point and the wheel, and the unilateral tyre; each absorber corner its stroke stops,
its actuator's force limit and lag, and the semi-active damper of its actuator and
damper (``ABSORBER_DEFAULTS``).
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Contact, Damper, Deflection, RelativeVelocity, Road, Spring, Stop,
)

from ._quarter_car import actuator_limits

__all__ = ["corner", "absorber", "comfort_outputs", "join", "CORNER_DEFAULTS"]

# Stops from the static ride height as on the quarter car (8 cm bump, 10 cm rebound); stops about
# 10 times the car's suspension springs (kf = 19960, kr = 17500 N/m), the bump stop progressive (its
# cubic term equals the linear one at sqrt(2e5/2e8) = 3.2 cm of penetration).
CORNER_DEFAULTS = {"gap_bump": 0.08, "gap_rebound": 0.10, "k_bump": 2.0e5, "k3_bump": 2.0e8, "k_rebound": 2.0e5}

# Weights of the suspension strokes (rho1), tyre deflections (rho2), actuator forces (rho3).


def corner(tag: str, point: str, axle: str, position: str) -> dict:
    """Wheel ``n<tag>``, road ``<tag>`` and the suspension at body point ``point`` (axle ``f`` or ``r``)."""
    return {
        "bodies": (Body("n" + tag, mass="mn" + axle, hangs_from="kt" + tag, description=f"unsprung mass {tag}"),),
        "roads": (Road(tag, elevation="h" + tag, velocity="d" + tag, position=position,
                       description=f"road elevation under wheel {tag}"),),
        "elements": (
            Spring("k" + tag, point, "n" + tag, stiffness="k" + axle),
            Damper("c" + tag, point, "n" + tag, damping="c" + axle),
            Spring("kt" + tag, "n" + tag, tag, stiffness="kt" + axle),
        ),
        "outputs": (
            Deflection("stroke_" + tag, point, "n" + tag, f"suspension stroke {tag}"),
            Deflection("tyre_" + tag, "n" + tag, tag, f"tyre deflection {tag}"),
        ),
        "cost": (("stroke_" + tag, "rho1"), ("tyre_" + tag, "rho2")),
        "limits": (
            Stop("bump_" + tag, point, "n" + tag, gap="gap_bump", stiffness="k_bump", progression="k3_bump"),
            Stop("rebound_" + tag, point, "n" + tag, gap="gap_rebound", stiffness="k_rebound", side="rebound"),
            Contact("kt" + tag),
        ),
        "defaults": CORNER_DEFAULTS,
    }


def absorber(tag: str, point: str, axle: str) -> dict:
    """The paper's active absorber ``d<tag>`` at body point ``point``; actuator ``u<tag>``."""
    return {
        "bodies": (Body("d" + tag, mass="md" + axle, hangs_from="kd" + tag, description=f"absorber mass {tag}"),),
        "roads": (),
        "elements": (
            Spring("kd" + tag, "d" + tag, point, stiffness="kd" + axle),
            Damper("cd" + tag, "d" + tag, point, damping="cd" + axle),
            Actuator("u" + tag, "d" + tag, point),
        ),
        "outputs": (
            Deflection("absorber_stroke_" + tag, "d" + tag, point, f"absorber travel {tag}"),
            ActuatorForce("actuator_force_" + tag, "u" + tag, f"control force {tag}"),
            RelativeVelocity("actuator_velocity_" + tag, "d" + tag, point, f"actuator velocity {tag}"),
        ),
        "cost": (("actuator_force_" + tag, "rho3"),),
        "limits": _absorber_limits(tag, point)[0],
        "defaults": _absorber_limits(tag, point)[1],
    }


def _absorber_limits(tag: str, point: str) -> tuple:
    """The absorber corner's limits: the absorbers of :mod:`avabsorber.vehicle.cars` (md 23 and 13 kg,
    kd 905 and 794 N/m, cd 37 and 26 N*s/m front and rear): stroke stops +-0.08 m about 10 kd stiff
    (1e4 N/m), the semi-active damper from 3 N*s/m (about 0.1 cd) to 200 N*s/m (the smaller of the
    critical dampings 2 sqrt(kd md), 291 and 204 N*s/m); force limit and lag as on the quarter car."""
    # one symbol pair for the damping range of every corner
    return actuator_limits("u" + tag, "d" + tag, point, "cd" + tag, stop_stiffness=1.0e4, c_min=3.0, c_max=200.0,
                           range_names=("cd_min", "cd_max"))


def comfort_outputs(roll: bool) -> tuple:
    """Heave, pitch (and roll) acceleration of the body and the acceleration at the driver's seat."""
    from avabsorber.derive.layout import AngularAcceleration

    out = (
        Acceleration("heave_acceleration", "s", "comfort: heave acceleration zs'' at the centre of mass"),
        AngularAcceleration("pitch_acceleration", "s", "pitch", "comfort: pitch acceleration thetas''", role="comfort"),
    )
    if roll:
        out += (AngularAcceleration("roll_acceleration", "s", "roll", "comfort: roll acceleration phis''", role="comfort"),)
    return out + (Acceleration("seat_acceleration", "s.seat", "comfort of the driver at the seat"),)


def join(*parts: dict) -> dict:
    """The parts' tuples concatenated, key by key, and their defaults merged."""
    keys = ("bodies", "roads", "elements", "outputs", "cost", "limits")
    out = {k: sum((p.get(k, ()) for p in parts), ()) for k in keys}
    out["defaults"] = {k: v for p in parts for k, v in p.get("defaults", {}).items()}
    return out
