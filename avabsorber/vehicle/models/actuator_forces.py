"""The forces an actuator can give: a semi-active damper's quadrants, a force limit, a lag with a rate limit.

Pure batched laws (numpy broadcasting), used by the nonlinear simulation
(:mod:`avabsorber.vehicle.measures.nonlinear_simulation`) to turn a controller's
command into the force applied, and by the semi-active designs
(:mod:`avabsorber.vehicle.designs.semi_active`).
"""

from __future__ import annotations

import numpy as np

from ...numerics._checks import _array, _nonnegative, _positive

__all__ = ["semi_active_force", "saturate", "actuator_rate"]


def _bound(c: np.ndarray, v: np.ndarray) -> np.ndarray:
    """-c v, with 0 where v = 0 even for an infinite c (the damper's force at rest)."""
    with np.errstate(invalid="ignore"):
        return np.where(v == 0, 0.0, -c * v)


def semi_active_force(u_cmd, v, c_nom, c_min, c_max) -> np.ndarray:
    """The actuator part u of a semi-active damper, clipped to what the damper can give.

    The total force on the end a is F = -c_nom v + u; the damper gives
    F = -c v with c in [c_min, c_max] only, i.e. F between -c_max v and
    -c_min v (its passive quadrants: F v <= 0, c_min |v| <= |F| <= c_max |v|).
    The commanded total force -c_nom v + u_cmd is clipped to that interval
    (the nearest force the damper can give) and u = F + c_nom v returned.  At
    v = 0 the damper gives no force whatever its c, so F = 0 and u = 0.  A
    command inside the set is returned unchanged.

    Parameters
    ----------
    u_cmd : array_like
        Commanded actuator part [N] (e.g. -G x of a linear law).
    v : array_like
        The damper's rate za' - zb' [m/s].
    c_nom : array_like
        The damping of the damper in the linear model [N s/m], nonnegative.
    c_min, c_max : array_like
        The damping range [N s/m]: 0 <= c_min <= c_max; c_max may be inf.

    All broadcast (numpy rules).

    Returns
    -------
    ndarray
        u, with -c_nom v + u the damper's total force on a.
    """
    u_cmd, v = _array("u_cmd", u_cmd, 0), _array("v (the damper's rate, m/s)", v, 0)
    c_nom = _nonnegative("c_nom (the damper's linear damping, N*s/m)", c_nom)
    c_min = _nonnegative("c_min (the smallest damping, N*s/m)", c_min)
    c_max = _array("c_max (the largest damping, N*s/m)", c_max, 0, finite=False)
    if np.isnan(c_max).any() or (c_max < c_min).any():
        raise ValueError(f"c_max must be at least c_min (a damping range, N*s/m; inf allowed); got c_max "
                         f"{np.min(c_max):g} (its smallest) against c_min {np.max(c_min):g} (its largest)")
    return _semi_active_force(u_cmd, v, c_nom, c_min, c_max)


def _semi_active_range(v, c_nom, c_min, c_max) -> tuple:
    """(lo, hi): the actuator parts u a semi-active damper can give at rate v, its total force -c_nom v + u
    between -c_max v and -c_min v (arrays already checked)."""
    weak, strong = _bound(c_min, v), _bound(c_max, v)
    return np.minimum(weak, strong) + c_nom * v, np.maximum(weak, strong) + c_nom * v


def _semi_active_force(u_cmd, v, c_nom, c_min, c_max) -> np.ndarray:
    """:func:`semi_active_force` on arrays already checked (a simulation's inner loop)."""
    lo, hi = _semi_active_range(v, c_nom, c_min, c_max)
    return np.clip(u_cmd, lo, hi)


def saturate(u, F_max) -> np.ndarray:
    """u clipped to [-F_max, F_max] (an actuator's force limit, F_max > 0 [N]; inf for none)."""
    u = _array("u", u, 0)
    F_max = _array("F_max (the force limit, N)", F_max, 0, finite=False)
    if np.isnan(F_max).any() or (F_max <= 0).any():
        raise ValueError(f"F_max must be positive (a force limit, N; inf for none); got {np.min(F_max):g} "
                         "(its smallest)")
    return _saturate(u, F_max)


def _saturate(u: np.ndarray, F_max: np.ndarray) -> np.ndarray:
    """:func:`saturate` on arrays already checked: min(max(u, -F_max), F_max), np.clip's result, cheaper."""
    return np.minimum(np.maximum(u, -F_max), F_max)


def actuator_rate(F, u_cmd, tau, rate=np.inf) -> np.ndarray:
    """F' of an actuator with a first-order lag and a rate limit: clip((u_cmd - F) / tau, -rate, rate).

    Parameters
    ----------
    F : array_like
        The actuator's force now [N] (a state of the nonlinear simulation).
    u_cmd : array_like
        The commanded force [N].
    tau : array_like
        Time constant [s], positive.
    rate : array_like, optional
        Rate limit [N/s], positive; inf (the default) for none.
    """
    F, u_cmd = _array("F", F, 0), _array("u_cmd", u_cmd, 0)
    tau = _positive("tau (the actuator's time constant, s)", tau)
    rate = _array("rate (the rate limit, N/s)", rate, 0, finite=False)
    if np.isnan(rate).any() or (rate <= 0).any():
        raise ValueError(f"rate must be positive (a rate limit, N/s; inf for none); got {np.min(rate):g}")
    return _actuator_rate(F, u_cmd, tau, rate)


def _actuator_rate(F: np.ndarray, u_cmd: np.ndarray, tau: np.ndarray, rate: np.ndarray | None) -> np.ndarray:
    """:func:`actuator_rate` on arrays already checked; ``rate`` None: no rate limit (every rate inf)."""
    lag = (u_cmd - F) / tau
    return lag if rate is None else _saturate(lag, rate)
