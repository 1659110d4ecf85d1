"""Quarter car with a vibration absorber on the unsprung mass (wheel absorber).

The absorber mass mw hangs from the unsprung mass through kw and cw; the
actuator acts between them, +u on the absorber and -u on the unsprung mass
(u = 0 is the passive wheel absorber).  Same state convention as the paper's
eq. (4): x5 = zw - zn, x6 = zw'.
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout,
    RelativeVelocity, Road, Spring,
)

LAYOUT = Layout(
    name="wheel_absorber",
    description="quarter car with an active or passive vibration absorber on the unsprung mass",
    reference="the paper's model (Reina and Delle Rose 2016, Figure 1) with the absorber moved to the wheel",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
        Body("w", mass="mw", hangs_from="kw", description="wheel absorber mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Spring("kp", "n", "road", stiffness="kp"),
        Spring("kw", "w", "n", stiffness="kw"),
        Damper("cw", "w", "n", damping="cw"),
        Actuator("u", "w", "n"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
        Deflection("absorber_stroke", "w", "n", "absorber travel: zw - zn"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "w", "n", "actuator velocity zw' - zn'"),
    ),
    cost=(
        ("sprung_acceleration", 1),
        ("suspension_stroke", "rho1"),
        ("tyre_deflection", "rho2"),
        ("actuator_force", "rho3"),
    ),
)
