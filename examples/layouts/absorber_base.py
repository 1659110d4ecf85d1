"""The classical absorber problem, base excitation: an undamped primary on a moving base.

A primary mass M on a spring K to a road node, the base (no damper: the
undamped one-degree-of-freedom primary), and an absorber mass m on a spring
kd and a damper cd attached to it.  Two excitations are expressible:

- white base velocity, the road's own channel ``d`` (``noise="d"``, the
  vehicle models' excitation): the primary's deflection zp - h under it is
  the relative velocity under white base acceleration;
- white base acceleration a.  Relative to the base, a is the inertia
  (d'Alembert) force -M a on the primary and -m a on the absorber, here the
  two actuators ``fp`` and ``fa`` between each mass and the base, loop open,
  one white noise through both with coefficients (-M, -m):
  ``noise={"fp": -M, "fa": -m}`` in ``avabsorber.optimise``.  With the base
  still (its channel unused) the deflection zp - h is then the primary's
  displacement relative to the base.  Warburton (1982): it is least at
  f = sqrt(1 - mu/2) / (1 + mu), zeta = sqrt(mu (1 - mu/4) / (4 (1 + mu) (1 - mu/2))).

Regenerate with

    avabsorber derive examples/layouts/absorber_base.py --out my_models/
"""

from avabsorber.derive.layout import (
    Acceleration, Actuator, Body, Damper, Deflection, Layout, Road, Spring,
)

LAYOUT = Layout(
    name="absorber_base",
    description="undamped primary mass with a damped absorber on a moving base",
    reference="Warburton (1982), base excitation of an undamped primary",
    bodies=(
        Body("p", mass="M", hangs_from="K", description="primary mass"),
        Body("a", mass="m", hangs_from="kd", description="absorber mass"),
    ),
    roads=(Road("base", description="the base under the primary's spring"),),
    elements=(
        Spring("K", "p", "base", stiffness="K"),
        Spring("kd", "a", "p", stiffness="kd"),
        Damper("cd", "a", "p", damping="cd"),
        Actuator("fp", "p", "base"),
        Actuator("fa", "a", "base"),
    ),
    outputs=(
        Deflection("relative_displacement", "p", "base", "primary relative to the base: zp - h"),
        Deflection("absorber_stroke", "a", "p", "absorber travel: za - zp"),
        Acceleration("primary_acceleration", "p", "absolute acceleration of the primary: zp''"),
    ),
    cost=(("relative_displacement", 1),),
)
