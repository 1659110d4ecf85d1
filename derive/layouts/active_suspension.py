"""Standard active suspension (paper, Section 4.3, Figure 7; Butsuen 1989).

The actuator acts in parallel with k and c between the sprung and the unsprung
mass: +u on the sprung mass, -u on the unsprung mass.
"""

from avabsorber.derive.layout import Actuator, ActuatorForce, Layout, RelativeVelocity

from ._quarter_car import BODIES, COST_ACTIVE, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS, actuator_limits

# The actuator across the suspension (its travel limited by the suspension's stops) with the
# suspension damper c = 2801 N*s/m as the semi-active damper: from 0.1 c to the critical damping
# of the sprung mass on k, 2 sqrt(k ms) = 7087 N*s/m.
ACTUATOR_LIMITS = actuator_limits("u", "s", "n", "c", stop_stiffness=0.0, c_min=300.0, c_max=7000.0,
                                  stops=False)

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
    limits=LIMITS + ACTUATOR_LIMITS[0],
    defaults=DEFAULTS | ACTUATOR_LIMITS[1],
)
