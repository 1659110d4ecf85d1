"""The nonlinear elements of a generated model, as runtime data (numpy only).

A generated module lists its nonlinear elements (stops, tyres that lift off,
asymmetric dampers; the columns of phi in ``x' = A x + B1 d + B2 u + Bf phi``),
their parameters with documented defaults, its actuators' limits and its
semi-active dampers (:data:`~.contract.NONLINEAR`).  :func:`nonlinear_elements`
reads them into one frozen :class:`NonlinearElements`; a module generated
before they existed gives an empty one.  :func:`nonlinear_values` completes
the values a caller gives with those defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType
from typing import Mapping

from . import contract

__all__ = ["NonlinearElements", "nonlinear_elements", "nonlinear_values"]


@dataclass(frozen=True)
class NonlinearElements:
    """What a model's layout says of its nonlinear elements and limits.

    Attributes
    ----------
    names, kinds, ends : tuple
        Per element, in the order of phi: its name, ``"stop"``, ``"contact"``
        (a tyre that lifts off) or ``"damper"`` (asymmetric), and its nodes
        ``(a, b)`` (+phi on a).
    parameters, parameter_kinds, parameter_units : tuple
        The elements' and limits' parameters (not the linear model's).
    defaults : dict
        The documented default value of each of ``parameters``.
    actuator_limits : tuple
        ``(actuator, force limit, time constant, rate limit)`` symbols, ``""`` for none.
    semi_active : tuple
        ``(actuator, damper, c_min, c_max)`` symbols of each semi-active damper.
    semi_active_damping : tuple
        The damping parameter (c_nom) of each semi-active damper's damper.
    """

    names: tuple = ()
    kinds: tuple = ()
    ends: tuple = ()
    parameters: tuple = ()
    parameter_kinds: tuple = ()
    parameter_units: tuple = ()
    defaults: dict = field(default_factory=dict)
    actuator_limits: tuple = ()
    semi_active: tuple = ()
    semi_active_damping: tuple = ()

    @property
    def J(self) -> int:
        """Number of nonlinear elements (columns of phi)."""
        return len(self.names)


def nonlinear_elements(module: ModuleType) -> NonlinearElements:
    """The :class:`NonlinearElements` of a generated module (empty for one generated before them)."""
    if not hasattr(module, "NONLINEAR"):
        return NonlinearElements()
    where = getattr(module, "NAME", "?")
    names = tuple(module.NONLINEAR)
    parameters = tuple(module.NONLINEAR_PARAMETERS)
    defaults = dict(module.NONLINEAR_DEFAULTS)
    if (len(module.NONLINEAR_KINDS) != len(names) or len(module.NONLINEAR_ENDS) != len(names)
            or set(defaults) != set(parameters)):
        raise contract.ContractError(
            f"{where}: NONLINEAR_KINDS and NONLINEAR_ENDS must have one entry per element of NONLINEAR "
            f"({len(names)}) and NONLINEAR_DEFAULTS one value per NONLINEAR_PARAMETERS")
    return NonlinearElements(
        names=names, kinds=tuple(module.NONLINEAR_KINDS), ends=tuple(tuple(e) for e in module.NONLINEAR_ENDS),
        parameters=parameters, parameter_kinds=tuple(module.NONLINEAR_PARAMETER_KINDS),
        parameter_units=tuple(module.NONLINEAR_PARAMETER_UNITS), defaults=defaults,
        actuator_limits=tuple(tuple(x) for x in module.ACTUATOR_LIMITS),
        semi_active=tuple(tuple(x) for x in module.SEMI_ACTIVE),
        semi_active_damping=tuple(module.SEMI_ACTIVE_DAMPING),
    )


def nonlinear_values(elements: NonlinearElements, values: Mapping) -> dict:
    """The nonlinear parameters of ``values``, each missing one taken from ``elements.defaults``."""
    return {p: values[p] if p in values else elements.defaults[p] for p in elements.parameters}
