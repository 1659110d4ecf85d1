"""Quarter car whose suspension is a spring in parallel with an inerter in series with a damper.

The layout of Smith and Wang (2004), "Performance benefits in passive vehicle
suspensions employing inerters", Vehicle System Dynamics 42(4), 235-257 (after
Smith 2002): the spring k between the sprung and the unsprung mass, and in
parallel the inerter b from the sprung mass to a massless node t and the
damper c from t to the unsprung mass.  The branch's admittance is
``1/(1/(b s) + 1/c) = b c s / (b s + c)``.  The node's force balance
``b (zs'' - zt'') = c (zt' - zn')`` gives it inertance and one state, its
velocity ``zt'`` (no spring attaches to it, so its position enters no force:
no artificial zero mode).  The masses, k and kp take the paper's Table 1
values (Reina and Delle Rose 2016); b and c are design parameters.  As b
grows the branch tends to the plain damper c of the conventional car (a
small b leaves the body mode almost undamped: at the body frequency the
branch is nearly a pure inerter).
"""

from avabsorber.derive.layout import Damper, Inerter, Layout, Node

from ._quarter_car import BODIES, COST, DEFAULTS, ELEMENTS, LIMITS, OUTPUTS, ROADS

LAYOUT = Layout(
    name="series_inerter",
    description="quarter car with a spring in parallel with an inerter in series with a damper",
    reference="Smith and Wang (2004), Vehicle System Dynamics 42(4); Reina and Delle Rose (2016), Table 1",
    bodies=BODIES,
    roads=ROADS,
    nodes=(Node("t", description="massless node between the inerter and the damper"),),
    elements=(
        ELEMENTS[0],
        Inerter("b", "s", "t", inertance="b"),
        Damper("c", "t", "n", damping="c"),
        ELEMENTS[2],
    ),
    outputs=OUTPUTS,
    cost=COST,
    limits=LIMITS,
    defaults=DEFAULTS,
)
