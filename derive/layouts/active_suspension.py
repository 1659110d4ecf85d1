"""Standard active suspension (paper, Section 4.3, Figure 7; Butsuen 1989).

The actuator acts in parallel with k and c between the sprung and the unsprung
mass: +u on the sprung mass, -u on the unsprung mass.
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout,
    RelativeVelocity, Road, Spring,
)

LAYOUT = Layout(
    name="active_suspension",
    description="quarter car with an actuator in parallel with the suspension",
    reference="Reina and Delle Rose (2016), Section 4.3, Figure 7",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Spring("kp", "n", "road", stiffness="kp"),
        Actuator("u", "s", "n"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "s", "n", "actuator velocity zs' - zn' (power u*(x2 - x4))"),
    ),
    cost=(
        ("sprung_acceleration", 1),
        ("suspension_stroke", "rho1"),
        ("tyre_deflection", "rho2"),
        ("actuator_force", "rho3"),
    ),
)
