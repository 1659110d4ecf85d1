"""Parts the half and full cars share: corners, absorbers and their outputs and cost.

Body points are named by corner (``front``/``rear`` on the half car,
``fl``, ``fr``, ``rl``, ``rr`` on the full car).  Each corner has an unsprung
mass on its tyre spring over its own road node, and the suspension spring
and damper between the body point and the wheel; an absorber corner adds the
paper's absorber (Reina and Delle Rose 2016, Figure 1) at the body point.
Parameter values: :mod:`avabsorber.vehicle.cars`.
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, RelativeVelocity, Road, Spring,
)

__all__ = ["corner", "absorber", "comfort_outputs", "join"]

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
    }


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
    """The parts' tuples concatenated, key by key."""
    keys = ("bodies", "roads", "elements", "outputs", "cost")
    return {k: sum((p.get(k, ()) for p in parts), ()) for k in keys}
