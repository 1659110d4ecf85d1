"""Quarter car with a vibration absorber on the sprung mass (paper, Figure 1).

Reina and Delle Rose (2016), Section 2: eqs. (1)-(3), states (4).  The actuator
acts between the sprung mass and the absorber mass, +u on the absorber and -u on
the sprung mass; u = 0 is the passive absorber.
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout,
    RelativeVelocity, Road, Spring,
)

LAYOUT = Layout(
    name="absorber",
    description="quarter car with an active or passive vibration absorber on the sprung mass",
    reference="Reina and Delle Rose (2016), Figure 1, eqs. (1)-(7), (12)-(14)",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
        Body("d", mass="md", hangs_from="kd", description="absorber mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Spring("kp", "n", "road", stiffness="kp"),
        Spring("kd", "d", "s", stiffness="kd"),
        Damper("cd", "d", "s", damping="cd"),
        Actuator("u", "d", "s"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
        Deflection("absorber_stroke", "d", "s", "absorber travel: zd - zs"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "d", "s", "actuator velocity zd' - zs' (power u*(x6 - x2))"),
    ),
    cost=(
        ("sprung_acceleration", 1),
        ("suspension_stroke", "rho1"),
        ("tyre_deflection", "rho2"),
        ("actuator_force", "rho3"),
    ),
)
