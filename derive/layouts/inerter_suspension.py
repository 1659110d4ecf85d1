"""Quarter car with an inerter in parallel with the suspension spring and damper.

An inerter of inertance b between the sprung and the unsprung mass adds the
force -b (zs'' - zn'') on the sprung mass (and the opposite on the unsprung
mass): kinetic energy 1/2 b (zs' - zn')^2.  Passive; same states as the
conventional quarter car.
"""

from avabsorber.derive.layout import (
    Acceleration, Body, Damper, Deflection, Inerter, Layout, Road, Spring,
)

LAYOUT = Layout(
    name="inerter_suspension",
    description="quarter car with an inerter in parallel with the suspension",
    reference="Reina and Delle Rose (2016), Table 1, with an inerter added (Smith 2002)",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
        Inerter("b", "s", "n", inertance="b"),
        Spring("kp", "n", "road", stiffness="kp"),
    ),
    outputs=(
        Acceleration("sprung_acceleration", "s", "comfort: sprung-mass acceleration zs''"),
        Deflection("suspension_stroke", "s", "n", "rattle space: zs - zn"),
        Deflection("tyre_deflection", "n", "road", "road holding: zn - h"),
    ),
    cost=(
        ("sprung_acceleration", 1),
        ("suspension_stroke", "rho1"),
        ("tyre_deflection", "rho2"),
    ),
)
