"""Standard active suspension (paper, Section 4.3, Figure 7; Butsuen 1989).

The actuator acts in parallel with k and c between the sprung and the unsprung
mass: +u on the sprung mass, -u on the unsprung mass.
"""

from avabsorber.derive.layout import Actuator, ActuatorForce, Layout, RelativeVelocity

from ._quarter_car import BODIES, COST_ACTIVE, ELEMENTS, OUTPUTS, ROADS

LAYOUT = Layout(
    name="active_suspension",
    description="quarter car with an actuator in parallel with the suspension",
    reference="Reina and Delle Rose (2016), Section 4.3, Figure 7",
    bodies=BODIES,
    roads=ROADS,
    elements=ELEMENTS + (Actuator("u", "s", "n"),),
    outputs=OUTPUTS + (
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "s", "n", "actuator velocity zs' - zn' (power u*(x2 - x4))"),
    ),
    cost=COST_ACTIVE,
)
