"""Half car with the paper's active absorber at the front and at the rear of the body.

The half car of :mod:`~avabsorber.derive.layouts.half_car`, with an absorber mass on a spring and a
damper and an actuator (Reina and Delle Rose 2016, Figure 1) at each of the
body points ``front`` and ``rear``: 6 DOF, 2 controls, 2 roads.
"""

from avabsorber.derive.layout import Layout

from . import half_car
from ._car import absorber, join

PARTS = join(half_car.PARTS, absorber("front", "s.front", "f"), absorber("rear", "s.rear", "r"))

LAYOUT = Layout(
    name="half_car_absorbers",
    description="half car with an active absorber at the front and at the rear of the body",
    reference="Reina and Delle Rose (2016), Figure 1, at both axles of a half car (Ikenaga et al. 2000)",
    **PARTS,
)
