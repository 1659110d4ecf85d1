"""Batched frequency responses H(jw) = C (jw I - A)^-1 B + D.

Evaluated by a direct complex solve per design and frequency, over any batch
of designs and a vector of frequencies, in chunks that keep memory bounded.
The models' disturbance is the road velocity d = h'; the response to the road
displacement h is jw times it (:func:`road_displacement_response`).
"""

from __future__ import annotations

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _output_matrix, _input_matrix, _square
from ..loop.closed_loop import ClosedLoop
from ..roads.tracks import RoadTracks, _tracks

__all__ = ["frequency_response", "road_displacement_response"]

_MAX_ELEMENTS = 2**22  # complex entries per chunk of (designs x frequencies x n x n)


def _frequencies(omega) -> np.ndarray:
    if omega is None:
        raise TypeError("omega (angular frequencies, rad/s) is required")
    w = _array("omega", omega, 0)
    if w.ndim != 1 or (w < 0).any():
        raise ValueError(
            f"omega must be a 1-D array of nonnegative frequencies [rad/s]; got shape {w.shape}"
            + (f", smallest {w.min():g}" if w.size and (w < 0).any() else "")
        )
    return w


def _pole_error(M: np.ndarray, w: np.ndarray, start: int, shape: tuple) -> ValueError:
    """The error for (jw I - A) singular: which design and which frequency."""
    s = np.linalg.svd(M, compute_uv=False)  # (b, F, n)
    singular = s[..., -1] <= np.finfo(float).eps * M.shape[-1] * np.maximum(s[..., 0], np.finfo(float).tiny)
    if not singular.any():  # LAPACK refused a matrix the SVD finds merely ill-conditioned
        singular = s[..., -1] == s[..., -1].min()
    member, f = (int(i) for i in np.argwhere(singular)[0])
    mask = np.zeros(int(np.prod(shape, dtype=int)), dtype=bool)
    mask[start + member] = True
    where = "s = 0" if w[f] == 0 else f"s = j{w[f]:g}"
    return ValueError(
        f"the system has a pole on the imaginary axis at omega = {w[f]:g} rad/s ({where})"
        f"{_at(mask.reshape(shape))}: jw I - A is singular there, H(jw) is infinite; "
        "leave that frequency out"
    )


def frequency_response(A, B=None, C=None, D=None, *, omega=None, inputs: str = "road") -> np.ndarray:
    """H(jw) = C (jw I - A)^-1 B + D for a batch of systems, or of a closed loop.

    ``frequency_response(closed_loop, omega=w)`` is the response of a
    :class:`~avabsorber.vehicle.closed_loop.ClosedLoop`'s outputs to each of
    its road tracks, C (jw I - A)^-1 B1 E(jw), with the exact delay
    e^(-j w tau) of every contact (E the tie of the columns to the tracks,
    :func:`~avabsorber.vehicle.delay.tie_response`); ``inputs="all"`` appends
    the responses to its sensor noises (an LQG loop), ``inputs="noise"`` gives
    those alone.

    Parameters
    ----------
    A : array_like, shape (*S, n, n), or ClosedLoop
        (then B, C and D are not given)
    B : array_like, shape (*S, n, q)
    C : array_like, shape (*S, p, n)
    D : array_like, shape (*S, p, q), optional
    omega : array_like, shape (F,)
        Angular frequencies [rad/s], finite and nonnegative; keyword-only
        (a fourth positional argument is D, so ``frequency_response(A, B,
        C, w)`` is refused rather than read as D = w).

    Returns
    -------
    H : ndarray of complex, shape (*S, F, p, q)
        S is the broadcast batch shape of A, B, C and D.

    Raises
    ------
    ValueError
        Where jw I - A is singular (a pole of the system on the imaginary
        axis, at s = 0 for omega = 0), naming the frequency and the batch index.
    """
    loop = _closed_loop(A)
    if loop is not None:
        if B is not None or C is not None or D is not None:
            raise TypeError("frequency_response of a closed loop takes only omega: its A, B1 and C are its own")
        return _loop_response(loop, omega, inputs)
    if omega is None and D is not None:
        raise TypeError("frequency_response takes omega only by keyword: frequency_response(A, B, C, omega=w) or "
                        "frequency_response(A, B, C, D, omega=w); the fourth positional argument is D, and "
                        "omega was not given")
    A = _array("A", A, 2)
    n = _square("A", A)
    B = _input_matrix("B", B, n)
    C = _output_matrix("C", C, n)
    w = _frequencies(omega)
    p, q = C.shape[-2], B.shape[-1]
    named = {"A": A, "B": B, "C": C}
    if D is not None:
        D = _array("D", D, 2)
        if D.shape[-2:] != (p, q):
            raise ValueError(f"D must have shape (..., {p}, {q}) for the {p} outputs and {q} inputs; got {D.shape}")
        named["D"] = D
    named, shape = _broadcast(named, {k: 2 for k in named})
    A, B, C = (named[k].reshape((-1,) + named[k].shape[-2:]) for k in "ABC")
    size, F = A.shape[0], w.size
    out = np.empty((size, F, p, q), dtype=complex)
    # blocks of designs x frequencies of at most _MAX_ELEMENTS entries of jw I - A
    step = max(1, _MAX_ELEMENTS // max(1, F * n * n))
    f_step = F if F * n * n <= _MAX_ELEMENTS else max(1, _MAX_ELEMENTS // (n * n))
    eye = np.eye(n)
    for s in range(0, size, step):
        a, b, c = A[s:s + step], B[s:s + step], C[s:s + step]
        for f0 in range(0, F, max(1, f_step)):
            wf = w[f0:f0 + f_step]
            M = 1j * wf[None, :, None, None] * eye - a[:, None]
            try:
                X = np.linalg.solve(M, np.broadcast_to(b[:, None], M.shape[:2] + b.shape[-2:]).astype(complex))
            except np.linalg.LinAlgError:
                raise _pole_error(M, wf, s, shape) from None
            out[s:s + step, f0:f0 + f_step] = c[:, None] @ X
    out = out.reshape(shape + (F, p, q))
    if D is not None:
        out += named["D"][..., None, :, :]
    if not np.isfinite(out).all():  # a pole so close to jw that the solve overflowed
        bad = ~np.isfinite(out).reshape(shape + (-1,)).all(axis=-1)
        raise ValueError(f"the response is not finite{_at(bad)}: a pole lies on the imaginary axis at "
                         "one of the frequencies; leave it out")
    return out


def _loop_response(loop, omega, inputs: str) -> np.ndarray:
    """(*S, F, p, q [+ v]) of a closed loop: to its tracks, exact in the delays, and to its sensor noises."""
    if inputs not in ("road", "noise", "all"):
        raise ValueError(f'inputs must be "road", "noise" or "all"; got {inputs!r}')
    parts = []
    failed = np.asarray(loop.outcome.failed)
    if failed.any():  # an errors="nan" loop: its failed members (NaN matrices) answer NaN
        if loop.errors == "raise":
            loop._errors("raise", "frequency_response")
        from dataclasses import replace

        stand_in = lambda M, fill: np.where(failed[..., None, None], fill, M)
        n = loop.A.shape[-1]
        ok = replace(loop, A=stand_in(loop.A, -np.eye(n)), B1=stand_in(loop.B1, 0.0), C=stand_in(loop.C, 0.0),
                     G=stand_in(loop.G, 0.0), outcome=None,
                     B_noise=None if loop.B_noise is None else stand_in(loop.B_noise, 0.0))
        H = _loop_response(ok, omega, inputs)
        return np.where(failed[..., None, None, None], np.nan, H)
    if inputs != "noise":
        H = frequency_response(loop.A, loop.B1, loop.C, omega=omega)
        parts.append(H if not loop.delayed and loop.tracks.track == tuple(range(loop.tracks.r))
                     else tie_response(H, omega, loop.tracks))
    if inputs != "road":
        if loop.B_noise is None:
            if inputs == "noise":
                raise ValueError(f"a {loop.control} loop has no sensor noise input (only LQG has)")
        else:
            parts.append(frequency_response(loop.A, loop.B_noise, loop.C, omega=omega))
    if len(parts) == 1:
        return parts[0]
    shape = np.broadcast_shapes(*(P.shape[:-1] for P in parts))
    return np.concatenate([np.broadcast_to(P, shape + P.shape[-1:]) for P in parts], axis=-1)


def _closed_loop(value):
    """``value`` if it is a ClosedLoop (imported only then: design imports this module's users)."""
    return value if isinstance(value, ClosedLoop) else None


def road_displacement_response(H_velocity, omega) -> np.ndarray:
    """Response per unit road displacement h from the one per unit road velocity d = h': jw H.

    Parameters
    ----------
    H_velocity : array_like of complex, shape (*S, F, p, q)
        A response to d = h', as from :func:`frequency_response`.
    omega : array_like, shape (F,)
        Its angular frequencies [rad/s], finite and nonnegative.

    Returns
    -------
    ndarray of complex, shape (*S, F, p, q)
    """
    w = _frequencies(omega)
    if H_velocity is None:
        raise TypeError("H_velocity must be a real or complex array of shape (*S, F, p, q); got None")
    try:
        H = np.asarray(H_velocity)
    except ValueError:  # ragged nested lists
        raise TypeError(f"H_velocity must be a rectangular array of shape (*S, F, p, q); got a ragged "
                        f"{type(H_velocity).__name__}") from None
    if H.dtype.kind not in "iufc":
        raise TypeError(f"H_velocity must be a real or complex array; got dtype {H.dtype}")
    if H.ndim < 3 or H.shape[-3] != w.size:
        raise ValueError(
            f"H_velocity must have shape (*S, F, p, q) with F = {w.size} frequencies (len(omega)); got {H.shape}"
        )
    if not np.isfinite(H).all():
        raise ValueError("H_velocity must be finite; it has NaN or inf")
    return 1j * w[:, None, None] * H


# --------------------------------------------------------------------------- exact in the delay


def _tie_matrix(w: np.ndarray, tracks: RoadTracks) -> np.ndarray:
    """E(jw) of shape (*S, F, r, q): E[j, k] = e^(-j w tau_j) where column j is on track k."""
    phase = np.exp(-1j * tracks.delay[..., None, :] * w[:, None])  # (*S, F, r)
    return phase[..., None] * tracks.combination()


def tie_response(H, omega, tracks: RoadTracks) -> np.ndarray:
    """The response to each track from the response to each column: H_q(jw) = H(jw) E(jw).

    E[j, k] = e^(-j w tau_j) where column j is on track k, 0 elsewhere (the
    exact delay).

    Parameters
    ----------
    H : array_like of complex, shape (*S, F, p, r)
        Responses to the r disturbance columns (:func:`frequency_response` of
        A, B1, C).
    omega : array_like, shape (F,)
        Its angular frequencies [rad/s].
    tracks : RoadTracks
        r columns.

    Returns
    -------
    ndarray of complex, shape (*S', F, p, q)
    """
    w = _frequencies(omega)
    if H is None:
        raise TypeError("H must be a real or complex array of shape (*S, F, p, r); got None")
    H = np.asarray(H)
    if H.dtype.kind not in "iufc":
        raise TypeError(f"H must be a real or complex array; got dtype {H.dtype}")
    if H.ndim < 3 or H.shape[-3] != w.size:
        raise ValueError(f"H must have shape (*S, F, p, r) with F = {w.size} frequencies (len(omega)); "
                         f"got {H.shape}")
    if not np.isfinite(H).all():
        raise ValueError("H must be finite; it has NaN or inf")
    tracks = _tracks(tracks, H.shape[-1])
    E = _tie_matrix(w, tracks)
    try:
        return H @ E
    except ValueError:
        raise ValueError(f"batch shapes do not broadcast: H {H.shape[:-3]}, tracks' delay {tracks.shape}") from None


def delayed_frequency_response(closed_loop, omega, tracks: RoadTracks | None = None) -> np.ndarray:
    """Response of a closed loop's outputs to each road track, with the exact delay, (*S', F, p, q).

    H_q(jw) = C (jw I - A)^-1 B1 E(jw) (see :func:`tie_response`).  A
    :class:`~avabsorber.vehicle.closed_loop.ClosedLoop` brings its tracks;
    ``tracks`` re-ties the road columns of a loop that has none delayed.
    """
    if not isinstance(closed_loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from design); got {type(closed_loop).__name__}")
    if tracks is not None:
        if closed_loop.delayed:
            raise TypeError("the closed loop has its own delayed tracks; do not pass tracks")
        tracks = _tracks(tracks, closed_loop.B1.shape[-1])
    else:
        tracks = closed_loop.tracks
    return tie_response(frequency_response(closed_loop.A, closed_loop.B1, closed_loop.C, omega=omega), omega, tracks)
