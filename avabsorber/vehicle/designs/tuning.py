"""Classical tuning rules of the paper (Section 4.1).

- Optimum suspension damping for comfort (Genta and Morello 2009):
  c_opt = sqrt(k ms / 2) sqrt((kp + 2 k) / kp).
- Den Hartog's equal-peak tuning of the absorber (eq. 17):
  kd = k ms md / (ms + md)^2,  cd = md / (ms + md) sqrt(3/2 kd ms^2 / (ms + md)).
- Damping ratio of the suspension: xi = c / (2 sqrt(ms k)).
- Absorber mass: md = ms / 20.

Every function takes numbers or arrays that broadcast together (numpy rules)
and returns arrays of the broadcast shape; values must be finite, masses and
stiffnesses positive, damping and damping ratios nonnegative.
"""

from __future__ import annotations

import numpy as np

from ...numerics._checks import _nonnegative, _positive

__all__ = ["c_opt", "den_hartog", "damping_ratio", "damping_from_ratio", "absorber_mass"]


def _together(**arrays) -> None:
    try:
        np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        desc = ", ".join(f"{k} {a.shape}" for k, a in arrays.items())
        raise ValueError(f"the arguments must broadcast to one shape; got {desc}") from None


def _finite(result: np.ndarray, **arrays) -> np.ndarray:
    """Refuse a result that over- or underflowed.

    The rules are computed in scale-safe forms (ratios first), so only
    magnitudes beyond floating-point range fail: inf, or 0 from positive inputs.
    """
    positive = np.all(np.broadcast_arrays(*(a > 0 for a in arrays.values())), axis=0)
    bad = ~np.isfinite(result) | ((result == 0) & positive)
    if np.any(bad):
        desc = ", ".join(f"{k} {float(np.max(a)):g}" if a.size == 1 else f"{k} from {float(np.min(a)):g} to "
                         f"{float(np.max(a)):g}" for k, a in arrays.items())
        raise ValueError(f"the result over- or underflows for {desc}: the magnitudes are out of floating-point "
                         "range (give the values in SI units)")
    return result


def c_opt(ms, k, kp) -> np.ndarray:
    """Damping that minimises sprung-mass acceleration [N s/m] (Genta and Morello)."""
    ms, k, kp = _positive("ms", ms), _positive("k", k), _positive("kp", kp)
    _together(ms=ms, k=k, kp=kp)
    with np.errstate(all="ignore"):  # overflow is refused by name below
        c = np.sqrt(k) * np.sqrt(ms / 2) * np.sqrt(1 + 2 * (k / kp))
    return _finite(c, ms=ms, k=k, kp=kp)


def den_hartog(ms, md, k) -> tuple:
    """(kd, cd) of eq. (17) [N/m, N s/m]."""
    ms, md, k = _positive("ms", ms), _positive("md", md), _positive("k", k)
    _together(ms=ms, md=md, k=k)
    with np.errstate(all="ignore"):  # ratios first, so that only out-of-range magnitudes fail
        r, s = md / (ms + md), ms / (ms + md)  # md/(ms+md), ms/(ms+md)
        kd = k * s * r
        cd = r * np.sqrt(1.5 * kd) * np.sqrt(ms) * np.sqrt(s)
    return _finite(kd, ms=ms, md=md, k=k), _finite(cd, ms=ms, md=md, k=k)


def damping_ratio(c, ms, k) -> np.ndarray:
    """xi = c / (2 sqrt(ms k))."""
    c, ms, k = _nonnegative("c", c), _positive("ms", ms), _positive("k", k)
    _together(c=c, ms=ms, k=k)
    with np.errstate(all="ignore"):
        xi = c / (2 * np.sqrt(ms) * np.sqrt(k))
    return _finite(xi, c=c, ms=ms, k=k)


def damping_from_ratio(xi, ms, k) -> np.ndarray:
    """c = 2 xi sqrt(ms k) [N s/m]."""
    xi, ms, k = _nonnegative("xi", xi), _positive("ms", ms), _positive("k", k)
    _together(xi=xi, ms=ms, k=k)
    with np.errstate(all="ignore"):
        c = 2 * xi * np.sqrt(ms) * np.sqrt(k)
    return _finite(c, xi=xi, ms=ms, k=k)


def absorber_mass(ms, fraction: float = 1 / 20) -> np.ndarray:
    """md = fraction * ms (the paper's 1/20)."""
    fraction, ms = _positive("fraction", fraction), _positive("ms", ms)
    _together(fraction=fraction, ms=ms)
    with np.errstate(all="ignore"):
        md = fraction * ms
    return _finite(md, fraction=fraction, ms=ms)
