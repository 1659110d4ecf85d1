"""Parts every shipped layout shares: the paper's quarter car and its cost.

The reference quarter car of Reina and Delle Rose (2016), Table 1: sprung mass
s on the unsprung mass n through k and c, and n on the road through the tyre
spring kp; the performance outputs of Section 2; the cost of eq. (12).
"""

from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Road, Spring

__all__ = ["BODIES", "ROADS", "ELEMENTS", "OUTPUTS", "COST", "COST_ACTIVE"]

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
