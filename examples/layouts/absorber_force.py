"""The classical absorber problem, force excitation: an undamped primary with a damped absorber.

A primary mass M on a spring K to the ground (no damper: the undamped
one-degree-of-freedom primary of Den Hartog and Warburton), and an absorber
mass m on a spring kd and a damper cd attached to it.  The excitation is a
force on the primary: the actuator ``f`` between the primary and the ground,
used as a white-noise force with the loop open (``noise="f"`` in
``avabsorber.optimise``).  The ground is a road node whose velocity channel
stays unused (zero).  Warburton (1982): the displacement of the primary under
a white force is least at the tuning f = sqrt(1 + mu/2) / (1 + mu) and the
absorber damping ratio zeta = sqrt(mu (1 + 3 mu/4) / (4 (1 + mu) (1 + mu/2))),
mu = m / M.  Regenerate with

    avabsorber derive examples/layouts/absorber_force.py --out my_models/
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, Body, Damper, Deflection, Layout, Road, Spring,
)

LAYOUT = Layout(
    name="absorber_force",
    description="undamped primary mass with a damped absorber, excited by a force on the primary",
    reference="Warburton (1982), force excitation of an undamped primary; Den Hartog (1956)",
    bodies=(
        Body("p", mass="M", hangs_from="K", description="primary mass"),
        Body("a", mass="m", hangs_from="kd", description="absorber mass"),
    ),
    roads=(Road("ground", description="the fixed ground (its velocity channel is not used)"),),
    elements=(
        Spring("K", "p", "ground", stiffness="K"),
        Spring("kd", "a", "p", stiffness="kd"),
        Damper("cd", "a", "p", damping="cd"),
        Actuator("f", "p", "ground"),
    ),
    outputs=(
        Deflection("primary_displacement", "p", "ground", "displacement of the primary: zp - ground"),
        Deflection("absorber_stroke", "a", "p", "absorber travel: za - zp"),
        Acceleration("primary_acceleration", "p", "acceleration of the primary: zp''"),
    ),
    cost=(("primary_displacement", 1),),
)
