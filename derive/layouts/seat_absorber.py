"""Quarter car with a seat-and-driver mass and the body absorber (4 DOF).

The driver and seat, mass mh, sit on the sprung mass through the seat spring
ks and damper cs; the paper's absorber (md, kd, cd, actuator u between the
sprung and the absorber mass) stays.  Driver acceleration is an output; the
cost is the paper's eq. (12), so its J compares with the other layouts'.
"""

from avabsorber.derive.layout import Acceleration, Body, Damper, Deflection, Layout, Spring

from . import absorber
from ._quarter_car import COST_ACTIVE

LAYOUT = Layout(
    name="seat_absorber",
    description="quarter car with a seat and driver on the sprung mass and a body absorber",
    reference="the paper's model (Reina and Delle Rose 2016, Figure 1) with a seat degree of freedom",
    bodies=(Body("s", mass="ms", hangs_from="k", description="sprung mass without the driver"),)
    + absorber.LAYOUT.bodies[1:] + (Body("h", mass="mh", hangs_from="ks", description="seat and driver"),),
    roads=absorber.LAYOUT.roads,
    elements=absorber.LAYOUT.elements + (
        Spring("ks", "h", "s", stiffness="ks"),
        Damper("cs", "h", "s", damping="cs"),
    ),
    outputs=absorber.LAYOUT.outputs + (
        Acceleration("driver_acceleration", "h", "comfort of the driver: zh''"),
        Deflection("seat_stroke", "h", "s", "seat travel: zh - zs"),
    ),
    cost=COST_ACTIVE,
    limits=absorber.LAYOUT.limits,
    defaults=absorber.LAYOUT.defaults,
)
