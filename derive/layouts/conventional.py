"""The reference quarter car without absorber (paper, Table 1)."""

from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Layout, Road, Spring

LAYOUT = Layout(
    name="conventional",
    description="reference passive quarter car without absorber",
    reference="Reina and Delle Rose (2016), Table 1; eqs. (1)-(2) and (12) with md = 0 and u = 0",
    bodies=(
        Body("s", mass="ms", hangs_from="k", description="sprung mass"),
        Body("n", mass="mn", hangs_from="kp", description="unsprung mass"),
    ),
    roads=(Road("road"),),
    elements=(
        Spring("k", "s", "n", stiffness="k"),
        Damper("c", "s", "n", damping="c"),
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
