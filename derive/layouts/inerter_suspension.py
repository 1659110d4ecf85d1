"""Quarter car with an inerter in parallel with the suspension spring and damper.

An inerter of inertance b between the sprung and the unsprung mass adds the
force -b (zs'' - zn'') on the sprung mass (and the opposite on the unsprung
mass): kinetic energy 1/2 b (zs' - zn')^2.  Passive; same states as the
conventional quarter car.
"""

from avabsorber.derive.layout import Inerter, Layout

from ._quarter_car import BODIES, COST, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS

LAYOUT = Layout(
    name="inerter_suspension",
    description="quarter car with an inerter in parallel with the suspension",
    reference="Reina and Delle Rose (2016), Table 1, with an inerter added (Smith 2002)",
    bodies=BODIES,
    roads=ROADS,
    elements=ELEMENTS[:2] + (Inerter("b", "s", "n", inertance="b"),) + ELEMENTS[2:],
    outputs=OUTPUTS,
    cost=COST,
    limits=LIMITS,
    defaults=DEFAULTS,
)
