"""A layout of one's own: the paper's quarter car with two absorbers.

An active absorber on the body (as in the paper) and a passive one on the
wheel.  Regenerate with

    avabsorber derive examples/two_absorbers.py --out my_models/
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout,
    RelativeVelocity, Road, Spring,
)

LAYOUT = Layout(
    name="two_absorbers",
    description="quarter car with an active body absorber and a passive wheel absorber",
    reference="Reina and Delle Rose (2016), Figure 1, with a second absorber on the wheel",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
        Body("d", mass="md", hangs_from="kd", description="body absorber mass"),
        Body("w", mass="mw", hangs_from="kw", description="wheel absorber mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Spring("kp", "n", "road", stiffness="kp"),
        Spring("kd", "d", "s", stiffness="kd"),
        Damper("cd", "d", "s", damping="cd"),
        Actuator("u", "d", "s"),
        Spring("kw", "w", "n", stiffness="kw"),
        Damper("cw", "w", "n", damping="cw"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
        Deflection("absorber_stroke", "d", "s", "body absorber travel: zd - zs"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "d", "s", "actuator velocity zd' - zs'"),
    ),
    cost=(
        ("sprung_acceleration", 1),
        ("suspension_stroke", "rho1"),
        ("tyre_deflection", "rho2"),
        ("actuator_force", "rho3"),
    ),
)
