"""Full car with the paper's active absorber at each corner of the body (11 DOF, 4 controls).

The full car of :mod:`~avabsorber.derive.layouts.full_car` with an absorber mass, spring, damper and
actuator (Reina and Delle Rose 2016, Figure 1) at each body point ``fl``,
``fr``, ``rl``, ``rr``.
"""

from avabsorber.derive.layout import Layout

from . import full_car
from ._car import absorber, join

PARTS = join(full_car.PARTS, *(absorber(tag, "s." + tag, tag[0]) for tag in ("fl", "fr", "rl", "rr")))

LAYOUT = Layout(
    name="full_car_absorbers",
    description="full car with an active absorber at each corner of the body",
    reference="Reina and Delle Rose (2016), Figure 1, at the four corners of a full car (Ikenaga et al. 2000)",
    road_cutoff="w0",
    **PARTS,
)
