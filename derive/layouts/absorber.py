"""Quarter car with a vibration absorber on the sprung mass (paper, Figure 1).

Reina and Delle Rose (2016), Section 2: eqs. (1)-(3), states (4).  The actuator
acts between the sprung mass and the absorber mass, +u on the absorber and -u on
the sprung mass; u = 0 is the passive absorber.
"""

from avabsorber.derive.layout import (
    Actuator, ActuatorForce, Body, Damper, Deflection, Layout, RelativeVelocity, Spring,
)

from ._quarter_car import ABSORBER_LIMITS, BODIES, COST_ACTIVE, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS

LAYOUT = Layout(
    name="absorber",
    description="quarter car with an active or passive vibration absorber on the sprung mass",
    reference="Reina and Delle Rose (2016), Figure 1, eqs. (1)-(7), (12)-(14)",
    bodies=BODIES + (Body("d", mass="md", hangs_from="kd", description="absorber mass"),),
    roads=ROADS,
    elements=ELEMENTS + (
        Spring("kd", "d", "s", stiffness="kd"),
        Damper("cd", "d", "s", damping="cd"),
        Actuator("u", "d", "s"),
    ),
    outputs=OUTPUTS + (
        Deflection("absorber_stroke", "d", "s", "absorber travel: zd - zs"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "d", "s", "actuator velocity zd' - zs' (power u*(x6 - x2))"),
    ),
    cost=COST_ACTIVE,
    limits=LIMITS + ABSORBER_LIMITS[0],
    defaults=DEFAULTS | ABSORBER_LIMITS[1],
)
