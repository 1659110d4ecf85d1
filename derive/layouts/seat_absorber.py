"""Quarter car with a seat-and-driver mass and the body absorber (4 DOF).

The driver and seat, mass mh, sit on the sprung mass through the seat spring
ks and damper cs; the paper's absorber (md, kd, cd, actuator u between the
sprung and the absorber mass) stays.  Driver acceleration is an output; the
cost is the paper's eq. (12), so its J compares with the other layouts'.
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, ActuatorForce, Body, Damper, Deflection, Layout,
    RelativeVelocity, Road, Spring,
)

LAYOUT = Layout(
    name="seat_absorber",
    description="quarter car with a seat and driver on the sprung mass and a body absorber",
    reference="the paper's model (Reina and Delle Rose 2016, Figure 1) with a seat degree of freedom",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass without the driver"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
        Body("d", mass="md", hangs_from="kd", description="absorber mass"),
        Body("h", mass="mh", hangs_from="ks", description="seat and driver"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Spring("kp", "n", "road", stiffness="kp"),
        Spring("kd", "d", "s", stiffness="kd"),
        Damper("cd", "d", "s", damping="cd"),
        Actuator("u", "d", "s"),
        Spring("ks", "h", "s", stiffness="ks"),
        Damper("cs", "h", "s", damping="cs"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "sprung-mass acceleration zs''"),
        Acceleration("driver_acceleration", "h", "comfort of the driver: zh''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
        Deflection("absorber_stroke", "d", "s", "absorber travel: zd - zs"),
        Deflection("seat_stroke", "h", "s", "seat travel: zh - zs"),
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
