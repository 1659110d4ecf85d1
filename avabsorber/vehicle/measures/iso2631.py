"""ISO 2631-1 frequency weightings: filters and weighted r.m.s. a_w (the shaped LQR: :mod:`~avabsorber.vehicle.designs.shaped`).

ISO 2631-1:1997, Annex A, defines each weighting by the product of four
analogue factors (p = j 2 pi f, w_i = 2 pi f_i)::

    band limiting, high pass    H_h = 1 / (1 + sqrt2 w1/p + (w1/p)^2)
    band limiting, low pass     H_l = 1 / (1 + sqrt2 p/w2 + (p/w2)^2)
    a-v transition              H_t = (1 + p/w3) / (1 + p/(Q4 w4) + (p/w4)^2)
    upward step                 H_s = (1 + p/(Q5 w5) + (p/w5)^2) / (1 + p/(Q6 w6) + (p/w6)^2) (w5/w6)^2

(both band-limiting filters are 2nd-order Butterworth, Q1 = Q2 = 1/sqrt2; a
frequency given as infinite drops its term, a missing upward step is 1).
Multiplied out, H_s is (p^2 + p w5/Q5 + w5^2) / (p^2 + p w6/Q6 + w6^2), so the
whole weighting is a cascade of four monic second-order sections, strictly
proper (H_l and H_t roll off), realised here as a state-space filter
(Aw, Bw, Cw, Dw = 0) of 6 or 8 states that can be put in series with any
output of any model (:func:`append_weighting`, :func:`weight_output`).

Constants (ISO 2631-1:1997 Table A.2, the same numbers as ISO 8041 for these
weightings), as reproduced in public sources: the Larson Davis HVM200
Reference Manual, Table 3.1 "Parameters and transfer functions of the
frequency weightings (source: ISO 8041)"
(https://www.easymanua.ls/larson-davis/hvm200/manual/686640?p=30), and the
MATLAB function ``Matlab/ISO2631.m`` of github.com/janiex/SimulinkMatlab.
The one-third-octave weighting factors of ISO 2631-1:1997 Table 3 (x1000)
used by the tests are those reproduced in several public vibration
packages (they agree with each other).

Weighted r.m.s. (ISO 2631-1 eq. 1, a_w = [1/T int a_w(t)^2 dt]^1/2) under
white road velocity of intensity W is exact by the H2 route: with the filter
in series the augmented closed loop x_a' = A_a x_a + B_a d has the steady
covariance A_a X + X A_a^T + B_a W B_a^T = 0, and a_w^2 = c_w X c_w^T
(:func:`weighted_rms`, a batched Lyapunov solve, no sampling).  From a time
history, :func:`filter_signal` applies the filter discretised either by the
exact zero-order hold (the sampled signal held over each step) or by the
bilinear (Tustin) map.

Frequency-shaped LQR (:func:`frequency_shaped_lqr`): the filter states join
the plant's, the weighted acceleration replaces the raw one in the cost of
eq. (12), and the LQR gain acts on plant and filter states, so the design
minimises what ISO 2631 measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _output_matrix, _flag, _input_matrix, _real_option, _square
from ...numerics.outcome import _check_errors, _quiet_members, _warn

__all__ = [
    "Weighting", "WEIGHTINGS", "get_weighting", "weighting_response", "weighting_filter",
    "append_weighting", "weight_output", "weighted_rms",
    "filter_signal", "signal_rms",
]

_INF = math.inf


@dataclass(frozen=True)
class Weighting:
    """One ISO 2631-1 frequency weighting (Annex A, Table A.2); frequencies in Hz.

    An absent factor has its frequencies infinite (``f3 = inf``: no
    numerator term in H_t; ``f3 = f4 = inf``: no a-v transition;
    ``f5 = f6 = inf``: no upward step).
    """

    name: str
    description: str
    f1: float
    f2: float
    f3: float
    f4: float
    Q4: float
    f5: float = _INF
    Q5: float = 1.0
    f6: float = _INF
    Q6: float = 1.0

    def sections(self) -> tuple:
        """Monic second-order sections (b2, b1, b0, w, Q) of N(p)/(p^2 + p w/Q + w^2), in cascade order."""
        w = {i: 2 * math.pi * getattr(self, f"f{i}") for i in range(1, 7)}
        out = [(1.0, 0.0, 0.0, w[1], 1 / math.sqrt(2)),  # high pass: p^2 / D
               (0.0, 0.0, w[2] ** 2, w[2], 1 / math.sqrt(2))]  # low pass: w2^2 / D
        if not math.isinf(w[4]):  # a-v transition: w4^2 (1 + p/w3) / D (none for Wj)
            b1 = 0.0 if math.isinf(w[3]) else w[4] ** 2 / w[3]
            out.append((0.0, b1, w[4] ** 2, w[4], self.Q4))
        if not math.isinf(w[5]):  # upward step: (p^2 + p w5/Q5 + w5^2) / D
            out.append((1.0, w[5] / self.Q5, w[5] ** 2, w[6], self.Q6))
        return tuple(out)

    @property
    def order(self) -> int:
        """Number of filter states."""
        return 2 * len(self.sections())


# ISO 2631-1:1997 Table A.2 (principal Wk, Wd, Wf; additional Wc, We, Wj).
WEIGHTINGS = {
    "Wk": Weighting("Wk", "vertical (z) whole-body vibration, seated, standing, recumbent",
                    0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": Weighting("Wd", "horizontal (x, y) whole-body vibration", 0.4, 100.0, 2.0, 2.0, 0.63),
    "Wf": Weighting("Wf", "vertical motion sickness", 0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
    "Wc": Weighting("Wc", "seat-back (x) vibration", 0.4, 100.0, 8.0, 8.0, 0.63),
    "We": Weighting("We", "rotational vibration", 0.4, 100.0, 1.0, 1.0, 0.63),
    "Wj": Weighting("Wj", "vertical vibration under the head, recumbent", 0.4, 100.0, _INF, _INF, 1.0,
                    3.75, 0.91, 5.32, 0.91),
}


def get_weighting(name) -> Weighting:
    """The :class:`Weighting` called ``name`` (``"Wk"``, ``"Wd"``, ``"Wf"``, ...), or a named error."""
    if isinstance(name, Weighting):
        return name
    if not isinstance(name, str) or name not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(WEIGHTINGS)} (ISO 2631-1); got {name!r}")
    return WEIGHTINGS[name]


def weighting_response(name, f) -> np.ndarray:
    """H(j 2 pi f) of the weighting as the product of its Annex A factors (closed form).

    Parameters
    ----------
    name : str or Weighting
    f : array_like
        Frequencies [Hz], finite and nonnegative.

    Returns
    -------
    ndarray of complex, the shape of ``f``
    """
    wt = get_weighting(name)
    f = _array("f (frequencies, Hz)", f, 0)
    if (f < 0).any():
        raise ValueError(f"f (frequencies, Hz) must be nonnegative; got smallest {f.min():g}")
    p = 2j * math.pi * f
    w = {i: 2 * math.pi * getattr(wt, f"f{i}") for i in range(1, 7)}
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(p == 0, np.inf, 1 / np.where(p == 0, 1, p))
        hh = np.where(p == 0, 0.0, 1 / (1 + math.sqrt(2) * w[1] * inv + (w[1] * inv) ** 2))
    hl = 1 / (1 + math.sqrt(2) * p / w[2] + (p / w[2]) ** 2)
    ht = 1.0 if math.isinf(w[4]) else (1 + p / w[3]) / (1 + p / (wt.Q4 * w[4]) + (p / w[4]) ** 2)
    if math.isinf(w[5]):
        hs = 1.0
    else:
        hs = (1 + p / (wt.Q5 * w[5]) + (p / w[5]) ** 2) / (1 + p / (wt.Q6 * w[6]) + (p / w[6]) ** 2) \
            * (w[5] / w[6]) ** 2
    return hh * hl * ht * hs


def _section(b2: float, b1: float, b0: float, w: float, Q: float) -> tuple:
    """(A, B, C, D) of N(p)/(p^2 + p w/Q + w^2), states scaled by w so entries are of order w.

    With A = [[0, w], [-w, -w/Q]], B = [0, w]^T the states are
    x1 = w^2/D u and x2 = p/w x1, so N/D = b2 + (c1 w^2 + c2 w p)/D with
    c1 = (b0 - b2 w^2)/w^2 and c2 = (b1 - b2 w/Q)/w.
    """
    A = np.array([[0.0, w], [-w, -w / Q]])
    B = np.array([[0.0], [w]])
    C = np.array([[(b0 - b2 * w * w) / (w * w), (b1 - b2 * w / Q) / w]])
    return A, B, C, np.array([[b2]])


def _series(first: tuple, second: tuple) -> tuple:
    """``second`` after ``first``: A = [[A1, 0], [B2 C1, A2]], B = [B1; B2 D1], C = [D2 C1, C2], D = D2 D1."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1], A[n1:, :n1], A[n1:, n1:] = A1, B2 @ C1, A2
    return A, np.vstack([B1, B2 @ D1]), np.hstack([D2 @ C1, C2]), D2 @ D1


def weighting_filter(name) -> tuple:
    """State-space filter (Aw, Bw, Cw, Dw) of an ISO 2631-1 weighting.

    xw' = Aw xw + Bw a, a_w = Cw xw + Dw a, with transfer function
    Cw (pI - Aw)^-1 Bw + Dw = H_h H_l H_t H_s (module docstring); Dw = 0.

    Returns
    -------
    Aw : ndarray, shape (nw, nw)
        Hurwitz, nw = 8 for Wk and Wf, 6 for Wd, Wc, We (no upward step) and Wj
        (no a-v transition).
    Bw : ndarray, shape (nw, 1)
    Cw : ndarray, shape (1, nw)
    Dw : ndarray, shape (1, 1)
    """
    sections = [_section(*s) for s in get_weighting(name).sections()]
    system = sections[0]
    for s in sections[1:]:
        system = _series(system, s)
    return system


def append_weighting(A, B, C, output: int, weighting="Wk", D=None) -> tuple:
    """Put a weighting filter in series with row ``output`` of y = C x + D d.

    The augmented system has states [x; xw] and one more output, the
    weighted one, last::

        A_a = [[A, 0], [Bw c, Aw]],   B_a = [B; Bw d],
        C_a = [[C, 0], [Dw c, Cw]],   D_a = [D; Dw d]

    with c, d the chosen rows of C and D.  Batch axes broadcast (numpy rules).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, q)
    C : array_like, shape (*S, p, n)
    output : int
        Row of C to weight (an acceleration, for ISO 2631).
    weighting : str or Weighting
    D : array_like, shape (*S, p, q), optional
        Zero if omitted.

    Returns
    -------
    (A_a, B_a, C_a, D_a) : ndarrays of shapes (*S, n+nw, n+nw), (*S, n+nw, q),
        (*S, p+1, n+nw), (*S, p+1, q)
    """
    Aw, Bw, Cw, Dw = weighting_filter(weighting)
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n)
    C = _output_matrix("C", C, n)
    p, q = C.shape[-2], B.shape[-1]
    if isinstance(output, (bool, np.bool_)) or not isinstance(output, (int, np.integer)) or not -p <= output < p:
        raise ValueError(f"output must be a row index of C (an integer in [0, {p})); got {output!r}")
    if D is None:
        D = np.zeros(C.shape[:-2] + (p, q))
    D = _array("D", D, 2)
    if D.shape[-2:] != (p, q):
        raise ValueError(f"D must have shape (..., {p}, {q}) for the {p} outputs and {q} inputs; got {D.shape}")
    named, shape = _broadcast({"A": A, "B": B, "C": C, "D": D}, {"A": 2, "B": 2, "C": 2, "D": 2})
    A, B, C, D = (named[k] for k in "ABCD")
    row = int(output) % p
    c, d = C[..., row:row + 1, :], D[..., row:row + 1, :]
    nw = Aw.shape[0]
    Aa = np.zeros(shape + (n + nw, n + nw))
    Aa[..., :n, :n], Aa[..., n:, :n], Aa[..., n:, n:] = A, Bw @ c, Aw
    Ba = np.concatenate([B, Bw @ d], axis=-2)
    Ca = np.zeros(shape + (p + 1, n + nw))
    Ca[..., :p, :n], Ca[..., p:, :n], Ca[..., p:, n:] = C, Dw @ c, Cw
    Da = np.concatenate([D, Dw @ d], axis=-2)
    return Aa, Ba, Ca, Da


_ROTATIONAL = ("We",)  # ISO 2631-1 weights rotational vibration (rad/s^2) with We, the others translational


def _acceleration_row(model, output, weighting=None) -> int:
    """Row of ``output`` in the model: an acceleration [m/s^2], or an angular one [rad/s^2] for ``We``."""
    if not isinstance(output, str):
        raise TypeError(f"output must be an output name (str); got {type(output).__name__} {output!r}")
    row = model.output_index(output)
    units = model.output_units
    rotational = weighting is not None and get_weighting(weighting).name in _ROTATIONAL
    unit = "rad/s^2" if rotational else "m/s^2"
    if units and units[row] != unit:
        what = "an angular acceleration (rad/s^2): We weights rotational vibration" if rotational else \
            "an acceleration (m/s^2): ISO 2631 weights accelerations (rad/s^2 with We)"
        raise ValueError(f"output {output!r} is in {units[row]}, not {what}; outputs in {unit} of {model.name} "
                         f"are {', '.join(o for o, u in zip(model.outputs, units) if u == unit) or 'none'}")
    return row


def _closed_loop(system, where: str):
    from ..loop.closed_loop import ClosedLoop  # the loop imports h2; keep the import order one-way

    if not isinstance(system, ClosedLoop):
        raise TypeError(f"{where} must be a ClosedLoop (from design); got {type(system).__name__}")
    return system


def _comfort_output(loop) -> str:
    """The acceleration ISO 2631 weights by default: the shaped one of a shaped design, else the comfort output."""
    if loop.controller.output is not None:
        return loop.controller.output
    return _default_acceleration(loop.model)


def _default_acceleration(model) -> str:
    """The model's first comfort output that is an acceleration (m/s^2): what ISO 2631-1 weights by default."""
    units = dict(zip(model.outputs, model.output_units))
    named = [o for o in model.outputs_with_role("comfort") if units.get(o) == "m/s^2"]
    if not named:
        raise ValueError(f"{model.name} has no comfort acceleration output (m/s^2, role 'comfort') for ISO 2631-1; "
                         "name one with output=")
    return named[0]


def weight_output(closed_loop, output: str | None = None, weighting=None):
    """The closed loop with the ISO 2631-1 ``weighting`` in series with ``output``: a ClosedLoop.

    Its states are the loop's then ``"<weighting>_1"``, ...; its outputs the
    loop's then ``"<output>_<weighting>"`` (weight 0 in J); its road tracks,
    delays and sensor noises the loop's.

    Parameters
    ----------
    closed_loop : ClosedLoop
    output : str, optional
        An acceleration output of the model (unit m/s^2; an angular one,
        rad/s^2, with ``We``, ISO 2631-1's rotational weighting); the
        model's comfort output by default.
    weighting : str or Weighting, optional
        ``"Wk"`` (vertical, the default), ``"Wd"``, ``"Wf"``, ...
    """
    from dataclasses import replace

    cl = _closed_loop(closed_loop, "closed_loop")
    if weighting is None:
        weighting = cl.controller.weighting if cl.controller.weighting is not None else "Wk"
    output = _comfort_output(cl) if output is None else output
    wt = get_weighting(weighting)
    _acceleration_row(cl.model, output, wt)
    row = cl.output_index(output)
    r = cl.B1.shape[-1]
    B = cl.B1 if cl.B_noise is None else np.concatenate([cl.B1, cl.B_noise], axis=-1)
    with np.errstate(invalid="ignore"):
        A, B, C, _ = _append_nan_ok(cl.A, B, cl.C, row, wt)
    names = tuple(f"{wt.name}_{i + 1}" for i in range(wt.order))
    pad = lambda M: np.concatenate([M, np.zeros(M.shape[:-1] + (wt.order,))], axis=-1)
    w = cl.output_weights
    return replace(cl, A=A, B1=np.ascontiguousarray(B[..., :r]), C=C, G=pad(cl.G),
                   output_weights=None if w is None else np.concatenate([w, np.zeros(w.shape[:-1] + (1,))], axis=-1),
                   state_names=cl.state_names + names, output_names=cl.output_names + (f"{output}_{wt.name}",),
                   B_noise=None if cl.B_noise is None else np.ascontiguousarray(B[..., r:]))


def _append_nan_ok(A, B, C, row: int, wt: Weighting) -> tuple:
    """:func:`append_weighting` for a closed loop whose failed members hold NaN."""
    bad = ~(np.isfinite(A).all(axis=(-1, -2)) & np.isfinite(C).all(axis=(-1, -2)))
    if not bad.any():
        return append_weighting(A, B, C, row, wt)
    A, C = np.where(bad[..., None, None], 0.0, A), np.where(bad[..., None, None], 0.0, C)
    out = append_weighting(A, B, C, row, wt)
    return tuple(np.where(bad[..., None, None], np.nan, M) for M in out)


def weighted_rms(closed_loop, W, output: str | None = None, weighting=None, *,
                 errors: str | None = None, return_outcome: bool = False):
    """ISO 2631-1 weighted r.m.s. a_w of an acceleration output, exactly (H2), shape S.

    a_w^2 = c_w X c_w^T with X the covariance of the loop with the filter in
    series (:func:`weight_output`), under the road tracks (exact in their
    delays) and the sensor noises; no sampling.

    Parameters
    ----------
    closed_loop : ClosedLoop
    W : float, array_like broadcasting to S, or IntensityMatrix
        Two-sided intensity of the road tracks [m^2/s] (required: a_w
        scales with sqrt(W)), e.g. ``road.iso_intensity("C", V)``.
    output : str, optional
        An acceleration output (m/s^2; an angular one, rad/s^2, with ``We``);
        the model's comfort output by default (a shaped design's: the one it weighs).
    weighting : str or Weighting, optional
        "Wk" by default (a shaped design's: its own).
    errors : {"raise", "nan"}, optional
        The closed loop's default if omitted: a failed design raises, or is NaN.
    return_outcome : bool
        Also return the :class:`BatchOutcome`.

    Returns
    -------
    a_w : ndarray, shape S [m/s^2]
    """
    from ..loop.closed_loop import rms

    return_outcome = _flag("return_outcome", return_outcome)
    cl = _closed_loop(closed_loop, "closed_loop")
    errors = cl.errors if errors is None else _check_errors(errors)
    if W is None:
        raise TypeError("W (road-velocity intensity, m^2/s) is required: a_w scales with sqrt(W); "
                        "e.g. road.iso_intensity('C', V)")
    if errors == "raise" and not cl.outcome.ok:
        raise ValueError(f"weighted_rms: the design failed{_at(cl.outcome.failed)}; pass errors='nan' for NaN there")
    ws = weight_output(cl, output, weighting)
    with _quiet_members():
        values, outcome = rms(ws, W, errors=errors, return_outcome=True)
    if errors == "nan":
        _warn("weighted_rms", outcome)
    a_w = values[ws.output_names[-1]]
    return (a_w, outcome) if return_outcome else a_w


def _discrete_filter(wt: Weighting, dt: float, method: str) -> tuple:
    from scipy.signal import cont2discrete  # scipy.signal costs time to import: only when used

    if method not in ("zoh", "bilinear"):
        raise ValueError(f'method must be "zoh" (exact for a signal held over each step) or "bilinear" '
                         f"(Tustin); got {method!r}")
    Ad, Bd, Cd, Dd, _ = cont2discrete(weighting_filter(wt), dt, method=method)
    return Ad, Bd, Cd, Dd


def filter_signal(signal, dt: float, weighting="Wk", *, method: str = "zoh") -> np.ndarray:
    """The weighted time history of sampled accelerations, filtered along the last axis.

    The filter of :func:`weighting_filter` starts at rest and is discretised

    - ``"zoh"``: exactly for a signal held over each step,
      [Ad Bd; 0 I] = expm([Aw Bw; 0 0] dt), xw[k+1] = Ad xw[k] + Bd a[k],
      a_w[k] = Cw xw[k] + Dw a[k];
    - ``"bilinear"``: the Tustin map p = (2/dt)(z-1)/(z+1).

    Both lose accuracy where the weighting's band (up to f2 = 100 Hz for Wk)
    approaches the Nyquist frequency 1/(2 dt): sample at 1 kHz or faster.

    Parameters
    ----------
    signal : array_like, shape (..., T)
        Samples [m/s^2] at t = 0, dt, ..., (T-1) dt.
    dt : float
        Sampling step [s], finite and positive.
    weighting : str or Weighting
    method : {"zoh", "bilinear"}

    Returns
    -------
    ndarray, shape (..., T)
    """
    wt = get_weighting(weighting)
    dt = _real_option("dt", dt)
    a = _array("signal", signal, 1)
    if a.shape[-1] < 1:
        raise ValueError(f"signal must have at least one sample on its last axis; got shape {a.shape}")
    Ad, Bd, Cd, Dd = _discrete_filter(wt, dt, method)
    lead, T = a.shape[:-1], a.shape[-1]
    u = a.reshape((-1, T))
    x = np.zeros((u.shape[0], Ad.shape[0]))
    out = np.empty_like(u)
    AdT, bd, cd, dd = Ad.T.copy(), Bd[:, 0], Cd[0], float(Dd[0, 0])
    for k in range(T):
        out[:, k] = x @ cd + dd * u[:, k]
        x = x @ AdT + u[:, k, None] * bd
    return out.reshape(lead + (T,))


def signal_rms(signal, dt: float, weighting="Wk", *, method: str = "zoh", burn_in: float = 0.0) -> np.ndarray:
    """a_w = [mean of a_w(t)^2]^1/2 of a sampled acceleration (ISO 2631-1 eq. 1), shape signal.shape[:-1].

    Filters with :func:`filter_signal` and averages after ``burn_in`` seconds
    (the filter starts at rest; its slowest mode, near f1, settles in a few
    1/(2 pi f1)).
    """
    weighted = filter_signal(signal, dt, weighting, method=method)
    burn_in = _real_option("burn_in", burn_in, positive=False)
    if burn_in < 0:
        raise ValueError(f"burn_in must be nonnegative (seconds left out at the start); got {burn_in!r}")
    start = int(math.ceil(burn_in / dt - 1e-9)) if burn_in > 0 else 0
    if weighted.shape[-1] - start < 2:
        raise ValueError(f"burn_in must leave at least 2 samples (the signal lasts {weighted.shape[-1] * dt:g} s); "
                         f"got {burn_in:g}")
    return np.sqrt(np.mean(weighted[..., start:] ** 2, axis=-1))


