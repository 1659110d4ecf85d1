"""Quarter car with a vibration absorber on the unsprung mass (wheel absorber).

The absorber mass mw hangs from the unsprung mass through kw and cw; the
actuator acts between them, +u on the absorber and -u on the unsprung mass
(u = 0 is the passive wheel absorber).  Same state convention as the paper's
eq. (4): x5 = zw - zn, x6 = zw'.
"""

from avabsorber.derive.layout import (
    Actuator, ActuatorForce, Body, Damper, Deflection, Layout, RelativeVelocity, Spring,
)

from ._quarter_car import BODIES, COST_ACTIVE, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS, actuator_limits

# The wheel absorber tuned to the wheel hop (as the comparison of avabsorber.apps.compare tunes it:
# mw = md, kw about 1.1e5 N/m, cw about 400 N*s/m): stroke stops about 10 kw stiff; the semi-active
# damper from 0.1 cw to about the critical damping 2 sqrt(kw mw) = 3.2e3 N*s/m.
ACTUATOR_LIMITS = actuator_limits("u", "w", "n", "cw", stop_stiffness=1.0e6, c_min=40.0, c_max=3000.0)

LAYOUT = Layout(
    name="wheel_absorber",
    description="quarter car with an active or passive vibration absorber on the unsprung mass",
    reference="the paper's model (Reina and Delle Rose 2016, Figure 1) with the absorber moved to the wheel",
    bodies=BODIES + (Body("w", mass="mw", hangs_from="kw", description="wheel absorber mass"),),
    roads=ROADS,
    elements=ELEMENTS + (
        Spring("kw", "w", "n", stiffness="kw"),
        Damper("cw", "w", "n", damping="cw"),
        Actuator("u", "w", "n"),
    ),
    outputs=OUTPUTS + (
        Deflection("absorber_stroke", "w", "n", "absorber travel: zw - zn"),
        ActuatorForce("actuator_force", "u", "control force u"),
        RelativeVelocity("actuator_velocity", "w", "n", "actuator velocity zw' - zn'"),
    ),
    cost=COST_ACTIVE,
    limits=LIMITS + ACTUATOR_LIMITS[0],
    defaults=DEFAULTS | ACTUATOR_LIMITS[1],
)
