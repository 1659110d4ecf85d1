"""The reference quarter car without absorber (paper, Table 1)."""

from avabsorber.derive.layout import Layout

from ._quarter_car import BODIES, COST, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS

LAYOUT = Layout(
    name="conventional",
    description="reference passive quarter car without absorber",
    reference="Reina and Delle Rose (2016), Table 1; eqs. (1)-(2) and (12) with md = 0 and u = 0",
    bodies=BODIES,
    roads=ROADS,
    elements=ELEMENTS,
    outputs=OUTPUTS,
    cost=COST,
    limits=LIMITS,
    defaults=DEFAULTS,
)
