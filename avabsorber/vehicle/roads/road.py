"""Road input: ISO 8608 classes, the paper's Table 2 and white-noise velocity.

Both descriptions give a road velocity d = h' that is white noise at speed V:

- ISO 8608: displacement PSD Gd(n) = Gd(n0) (n/n0)^-2, n0 = 0.1 cycle/m, so
  the slope dh/dx has the flat spectrum (2 pi n0)^2 Gd(n0) and d = V dh/dx is
  white with two-sided intensity W = 2 pi^2 n0^2 Gd(n0) V
  (one-sided, per Hz: 4 pi^2 n0^2 Gd(n0) V).
- The paper (Section 4.2, after Zuo and Nayfeh 2003): W = 2 pi Gr V with its
  Table 2 coefficients Gr.

Relation: the two agree when Gr = pi n0^2 Gd(n0) = 0.0314 Gd(n0).  The paper's
Table 2 is Gd(n0)/40 for every class (A: 16e-6/40 = 4e-7, ..., G: 65536e-6/40 =
16384e-7), so its intensity is 1/(0.4 pi) = 0.796 times the ISO intensity of
the class's geometric mean: 20 % less variance, 11 % less r.m.s.
"""

from __future__ import annotations

import math

import numpy as np

from ...numerics._checks import _array, _count, _real_option
# the one rule for reading an intensity lives in numerics; re-exported here, where the vehicle layer's users look
from ...numerics.intensity import (IntensityMatrix, _covariance_defects, _intensity, _refuse_ambiguous_square,
                                  intensity_matrix)

__all__ = [
    "N0",
    "ISO_GD",
    "PAPER_GR",
    "IntensityMatrix",
    "intensity_matrix",
    "iso_intensity",
    "paper_intensity",
    "paper_to_iso_ratio",
    "ROAD_SOURCES",
    "road_intensity",
    "white_noise",
]

N0 = 0.1  # cycle/m, ISO 8608 reference spatial frequency

# ISO 8608 geometric means of Gd(n0) [m^3] by class; class bounds are half and twice.
ISO_GD = {c: g * 1e-6 for c, g in zip("ABCDEFGH", (16, 64, 256, 1024, 4096, 16384, 65536, 262144))}

# Reina and Delle Rose (2016), Table 2: road roughness coefficient Gr [m^2 cycle/m].
PAPER_GR = {c: g * 1e-7 for c, g in zip("ABCDEFG", (4, 16, 64, 256, 1024, 4096, 16384))}


def _speed(V) -> np.ndarray:
    V = _array("V (vehicle speed, m/s)", V, 0)
    if np.any(V <= 0):
        raise ValueError(f"V (vehicle speed, m/s) must be finite and positive; got {V!r}")
    return V


def _lookup(table: dict, road_class: str, what: str) -> float:
    key = road_class.upper() if isinstance(road_class, str) else None
    if key not in table:
        raise ValueError(f"road_class must be one of {', '.join(table)} ({what}); got {road_class!r}")
    return table[key]


def iso_intensity(road_class: str, V, Gd: float | None = None) -> np.ndarray:
    """Two-sided intensity W = 2 pi^2 n0^2 Gd(n0) V [m^2/s] of d = h' for an ISO 8608 road.

    Parameters
    ----------
    road_class : str
        "A" to "H" (case-insensitive).
    V : float or array_like
        Vehicle speed [m/s], finite and positive.
    Gd : float, optional
        Overrides the class's geometric mean Gd(n0) [m^3], finite and positive.

    Returns
    -------
    ndarray, shape of V
    """
    # the class is checked even when Gd overrides its value: a wrong class is a mistake either way
    gd = _lookup(ISO_GD, road_class, "ISO 8608")
    gd = gd if Gd is None else _real_option("Gd", Gd)
    return 2 * math.pi**2 * N0**2 * gd * _speed(V)


def paper_intensity(road_class: str, V) -> np.ndarray:
    """The paper's W = 2 pi Gr V [m^2/s] with Gr of its Table 2 (Section 4.2).

    Parameters
    ----------
    road_class : str
        "A" to "G" (case-insensitive).
    V : float or array_like
        Vehicle speed [m/s], finite and positive.

    Returns
    -------
    ndarray, shape of V
    """
    return 2 * math.pi * _lookup(PAPER_GR, road_class, "paper Table 2") * _speed(V)


ROAD_SOURCES = ("iso", "paper")  # whose intensity a road class names (see road_intensity)


def road_intensity(road, V) -> np.ndarray:
    """W [m^2/s] of a road named by whose table and which class, at speed V.

    The choice of table is explicit because the two differ by 20 % in
    variance for the same class letter (module docstring):

    - ``("iso", "C")``: ISO 8608, W = 2 pi^2 n0^2 Gd(n0) V with the class's
      geometric mean Gd(n0) (:func:`iso_intensity`);
    - ``("paper", "C")``: the paper's Table 2, W = 2 pi Gr V
      (:func:`paper_intensity`).

    Parameters
    ----------
    road : tuple (source, class)
        ``source`` one of :data:`ROAD_SOURCES`, ``class`` a letter "A".."H"
        (ISO) or "A".."G" (paper), case-insensitive.
    V : float or array_like
        Vehicle speed [m/s], finite and positive.

    Returns
    -------
    ndarray, shape of V
    """
    if isinstance(road, str):
        raise TypeError(f"road must say whose intensity the class {road!r} names: road=('iso', {road!r}) for "
                        f"ISO 8608 or road=('paper', {road!r}) for the paper's Table 2 (they differ by 20 % "
                        "in variance)")
    if not (isinstance(road, (tuple, list)) and len(road) == 2 and isinstance(road[0], str)):
        raise TypeError(f"road must be a pair (source, class) such as ('iso', 'C') or ('paper', 'C'); "
                        f"got {type(road).__name__} {road!r:.60}")
    source = road[0].lower()
    if source not in ROAD_SOURCES:
        raise ValueError(f"road source must be one of {', '.join(map(repr, ROAD_SOURCES))}; got {road[0]!r}")
    if V is None:
        raise TypeError(f"V (vehicle speed, m/s) is required with road={tuple(road)!r}: the intensity is "
                        "proportional to the speed")
    return iso_intensity(road[1], V) if source == "iso" else paper_intensity(road[1], V)


def _given_intensity(W, road, V, where: str):
    """The intensity a caller gave: W itself, or ``road_intensity(road, V)``; never a default.

    Exactly one of ``W`` and ``road`` must be given; ``V`` only with ``road``.
    """
    if road is not None:
        if W is not None:
            raise TypeError(f"{where}: give W or road (with V), not both")
        return road_intensity(road, V)
    if V is not None:
        raise TypeError(f"{where}: V (vehicle speed) is only used with road=('iso' or 'paper', class); "
                        "give the intensity as W, or road and V")
    if W is None:
        raise TypeError(f"{where}: the road intensity is required: W=... [m^2/s] (e.g. "
                        "road.iso_intensity('C', V)), or road=('iso', 'C') or ('paper', 'C') with V=... [m/s]; "
                        "r.m.s. values scale with sqrt(W), so there is no default")
    return W


def paper_to_iso_ratio(road_class: str) -> float:
    """W of the paper over W of ISO 8608 for the same class and speed."""
    return float(paper_intensity(road_class, 1.0) / iso_intensity(road_class, 1.0))


def _not_covariance(X: np.ndarray, tolerance: float) -> np.ndarray:
    """Mask over the batch: True where a finite X is not symmetric positive semidefinite."""
    asymmetric, indefinite = _covariance_defects(X, tolerance)
    return asymmetric | indefinite


def _factor(M: np.ndarray) -> np.ndarray:
    """L with L L^T = M for symmetric positive semidefinite M (batched)."""
    vals, vecs = np.linalg.eigh(M)
    return vecs * np.sqrt(np.maximum(vals, 0.0))[..., None, :]


def _generator(rng) -> np.random.Generator:
    if isinstance(rng, (bool, np.bool_, float, str)):  # numpy would take True as the seed 1
        raise TypeError(f"rng must be a numpy Generator, an integer seed or None; got {type(rng).__name__} {rng!r}")
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"rng must be a numpy Generator, an integer seed or None; got {type(rng).__name__} "
                        f"({exc})") from None


def white_noise(W, dt: float, steps: int, shape: tuple = (), rng=None) -> np.ndarray:
    """Samples of white noise of intensity W held over steps of dt (zero-order hold).

    A sample held for dt has covariance W/dt, so that its integral over a step
    has the covariance W dt of the continuous process.

    Parameters
    ----------
    W : float, array_like or IntensityMatrix
        Two-sided intensity.  A number or an array that broadcasts to
        ``shape`` is a scalar intensity per sample entry; an
        :class:`IntensityMatrix` of shape (*B, q, q) correlates the last axis
        of ``shape`` (which must be q), its batch B broadcasting to ``shape[:-1]``.
    dt : float
        Step [s], finite and positive.
    steps : int
        Number of samples T, positive.
    shape : tuple of int
        Shape of one sample.
    rng : numpy Generator or seed, optional

    Returns
    -------
    ndarray, shape (steps, *shape)
    """
    steps = _count("steps", steps)
    dt = _real_option("dt", dt)
    if not (isinstance(shape, tuple) and all(isinstance(s, (int, np.integer)) and not isinstance(s, bool)
                                             and s >= 0 for s in shape)):
        raise ValueError(f"shape must be a tuple of nonnegative integers; got {shape!r}")
    rng = _generator(rng)
    if isinstance(W, IntensityMatrix):
        if not shape or shape[-1] != W.q:
            raise ValueError(
                f"shape must end with the {W.q} disturbances of the intensity matrix; got {shape!r}"
            )
        L = _factor(_intensity(W, W.q, shape[:-1]))
        z = rng.standard_normal((steps,) + shape)
        return np.einsum("...ij,...j->...i", L, z) / math.sqrt(dt)
    w = _array("W (noise intensity)", W, 0)
    if np.any(w < 0):
        raise ValueError(f"W (noise intensity) must be finite and nonnegative; got {W!r}")
    try:
        np.broadcast_to(w, shape)
    except ValueError:
        raise ValueError(f"W (noise intensity) of shape {w.shape} must broadcast to the sample shape {shape}") from None
    return rng.standard_normal((steps,) + shape) * np.sqrt(w / dt)
