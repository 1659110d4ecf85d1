"""Time simulation under sampled white-noise road velocity (paper Section 4.2).

Exact discretisation with a zero-order hold of the input: over a step dt,

    x[k+1] = Phi x[k] + Gamma d[k],   [Phi Gamma; 0 I] = expm([A B; 0 0] dt),

with d[k] held constant over the step (white noise of intensity W sampled as
variance W/dt, :func:`avabsorber.road.white_noise`).  Batched over designs
(*S) and road realisations (R): states advance as one stacked product per
step.  The steady covariance of this recursion solves the discrete Lyapunov
equation X = Phi X Phi^T + Gamma (W/dt) Gamma^T
(:func:`avabsorber.numerics.discretize.discrete_covariance`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ...numerics._checks import _array, _at, _broadcast, _count, _output_matrix, _real_option, _square, _transpose
from ...numerics.discretize import discretize
from ...numerics.recursion import lti_recursion
from ...numerics.lyapunov import NotStableError, solve_discrete_lyapunov, state_covariance
from ...numerics.outcome import _quiet_members
from ...numerics._progress import _check_progress, _progress
from ..roads.road import IntensityMatrix, _intensity, white_noise

__all__ = ["simulate_lti", "Simulation", "simulate_road", "actuator_power", "CoarseStepWarning",
           "WARN_ERROR", "MAX_ERROR", "WARN_STEP", "MAX_STEP"]

# The sampled-noise recursion under-estimates the variance of a mode of
# frequency w by about (w dt)^2 / 12, but an output that fast modes dominate
# (the force of an LQR loop) can lose several times that, and no bound in
# max|eig(A)| dt alone holds for every design (the active wheel absorber
# loses 0.59 h^2 at h = max|eig(A)| dt, more than a bound of h^2/2 allows).
# So the step is judged by the error itself: the variance of every kept output
# under the sampled recursion (discrete Lyapunov equation) against its
# continuous value (continuous Lyapunov equation).  Only members without a
# continuous steady state (A not Hurwitz) fall back to h and the bound h^2/2.
WARN_ERROR = 0.01  # relative variance error above 1 %: a CoarseStepWarning
MAX_ERROR = 0.10  # above 10 %: refused
WARN_STEP = math.sqrt(2 * WARN_ERROR)  # the fallback: h above 0.141 warns
MAX_STEP = math.sqrt(2 * MAX_ERROR)  # h above 0.447 is refused
_TINY_STEP = 1e-6  # h below this: the error (of order h^2) is not measured (Phi rounds towards I)


class CoarseStepWarning(RuntimeWarning):
    """The step dt resolves the fast modes only coarsely (variance error of an output above 1 %)."""


def simulate_lti(A, B, C, d, dt: float, x0=None, progress=None) -> tuple:
    """Outputs y[k] = C x[k] of the ZOH-discretised system driven by samples d.

    Exact for inputs held constant over each step:
    x[k+1] = Phi x[k] + Gamma d[k], [Phi Gamma; 0 I] = expm([A B; 0 0] dt).
    The recursion is :func:`avabsorber.numerics.recursion.lti_recursion`
    (blocked for few designs and realisations: 10x faster for one road of
    10^5 steps).

    Parameters
    ----------
    A : array_like, shape (*S, n, n)
    B : array_like, shape (*S, n, q)
    C : array_like, shape (*S, p, n)
    d : array_like, shape (T, *S, R, q)
        Input samples, held over each step (R realisations per design); S is
        the broadcast batch shape of A, B and C.
    dt : float
        Step [s], finite and positive.
    x0 : array_like, shape (n,), (R, n) or (*S, R, n), optional
        Initial state (zero if omitted), broadcast to (*S, R, n).
    progress : None, bool or callable(done, total)
        A progress bar of the steps: None (default) at a terminal or in a
        notebook once the run has taken a second, nothing otherwise; True or
        False force it on or off; a callable is called with (steps done,
        steps) instead.

    Returns
    -------
    y : ndarray, shape (*S, R, T, p)
        Outputs at t = 0, dt, ..., (T-1) dt.
    x_end : ndarray, shape (*S, R, n)
        State after the last step.
    """
    dt = _real_option("dt", dt)
    _check_progress(progress)
    A = _array("A", A, 2)
    n = _square("A", A)
    C = _output_matrix("C", C, n)
    named, shape = _broadcast({"A": A, "C": C}, {"A": 2, "C": 2})
    Phi, Gamma = discretize(np.broadcast_to(A, shape + (n, n)), B, dt)
    shape = Phi.shape[:-2]
    q = Gamma.shape[-1]
    C = np.broadcast_to(C, shape + C.shape[-2:])
    d = _array("d", d, 2)
    if d.shape[-1] != q or d.ndim != len(shape) + 3:
        raise ValueError(
            f"d must have shape (T, {', '.join(map(str, shape)) + ', ' if shape else ''}R, {q}); got {d.shape}"
        )
    R = d.shape[-2]
    if d.shape[1:-2] != shape:
        raise ValueError(f"d's design axes {d.shape[1:-2]} must equal the systems' batch shape {shape}")
    x = None if x0 is None else _initial_state(x0, shape + (R, n))
    with _progress(progress, d.shape[0], "simulate", "step") as bar:
        y, x = lti_recursion(Phi, Gamma, C, d, x, report=bar.to)
    return np.moveaxis(y, 0, -2), x




def _initial_state(x0, shape: tuple) -> np.ndarray:
    x0 = _array("x0", x0, 1)
    try:
        return np.array(np.broadcast_to(x0, shape))
    except ValueError:
        raise ValueError(
            f"x0 must have shape (n,), (R, n) or (*S, R, n) broadcasting to {shape} "
            f"(n = {shape[-1]} states); got {x0.shape}"
        ) from None


@dataclass(frozen=True)
class Simulation:
    """A road simulation.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times [s].
    outputs : dict
        {name: ndarray of shape (*S, R, T)}.
    d : ndarray, shape (T, *S, R, q)
        The road velocity samples.
    W : float, ndarray of shape S, or IntensityMatrix
        The intensity, as given.
    dt : float
        Step [s].
    """

    t: np.ndarray
    outputs: dict
    d: np.ndarray
    W: object
    dt: float

    def std(self, name: str, burn_in: float = 0.0) -> np.ndarray:
        """Standard deviation over time of output ``name`` after ``burn_in`` seconds, shape (*S, R)."""
        if name not in self.outputs:
            raise KeyError(f"no output {name!r} in this simulation; it has {', '.join(self.outputs)}")
        burn_in = _real_option("burn_in", burn_in, positive=False)
        if burn_in < 0:
            raise ValueError(f"burn_in must be finite and nonnegative [s]; got {burn_in!r}")
        keep = self.t >= burn_in
        if keep.sum() < 2:
            raise ValueError(f"burn_in must leave at least 2 samples (t ends at {self.t[-1]:g} s); got {burn_in:g}")
        return self.outputs[name][..., keep].std(axis=-1)


def _variance_error(A, B1, C, Wm, dt: float, judged: np.ndarray) -> tuple:
    """Relative variance error of every output row of C under the sampled recursion.

    For the members in ``judged`` (flat mask): X_c solves A X + X A^T + B1 W B1^T = 0,
    X_d solves X = Phi X Phi^T + Gamma (W/dt) Gamma^T, and the error of output
    c is |c X_d c^T / c X_c c^T - 1|.  Returns (worst error per flat member,
    the output row where it is worst, the mask of members actually measured);
    members without a continuous steady state (not Hurwitz) are not measured.
    """
    size = A.shape[0]
    error, row = np.zeros(size), np.zeros(size, dtype=int)
    todo = np.flatnonzero(judged)
    measured = np.zeros(size, dtype=bool)
    if not todo.size:
        return error, row, measured
    with _quiet_members():
        Xc, outcome = state_covariance(A[todo], B1[todo], IntensityMatrix(Wm[todo]), errors="nan",
                                       return_outcome=True)
    todo, Xc = todo[~outcome.failed], Xc[~outcome.failed]
    if not todo.size:
        return error, row, measured
    Phi, Gamma = discretize(A[todo], B1[todo], dt)
    try:
        Xd = solve_discrete_lyapunov(Phi, Gamma @ Wm[todo] @ _transpose(Gamma) / dt)
    except NotStableError:  # Phi rounds to a matrix on the unit circle: leave it to the fallback
        return error, row, measured
    c = C[todo]
    vc = np.einsum("bpi,bij,bpj->bp", c, Xc, c)
    vd = np.einsum("bpi,bij,bpj->bp", c, Xd, c)
    # an output is judged relative to its own scale (sum_j |c_j| sd(x_j))^2, free of the states' units
    scale = (np.abs(c) @ np.sqrt(np.maximum(np.diagonal(Xc, axis1=-2, axis2=-1), 0.0))[..., None])[..., 0] ** 2
    seen = vc > 1e-12 * scale
    rel = np.where(seen, np.abs(vd / np.where(seen, vc, 1.0) - 1.0), 0.0)
    error[todo], row[todo], measured[todo] = rel.max(axis=-1), rel.argmax(axis=-1), True
    return error, row, measured


def _check_step(A: np.ndarray, B1: np.ndarray, C: np.ndarray, Wm: np.ndarray, dt: float, names: tuple) -> None:
    """Refuse (error above MAX_ERROR) or warn (above WARN_ERROR) when dt is too coarse for the outputs kept.

    The error is measured (:func:`_variance_error`); a member without a
    continuous steady state is judged by h = max|eig(A)| dt against
    WARN_STEP and MAX_STEP (the bound h^2/2).
    """
    shape = A.shape[:-2]
    if not int(np.prod(shape, dtype=int)):
        return  # no designs: nothing to judge
    flat = lambda M: np.ascontiguousarray(np.broadcast_to(M, shape + M.shape[-2:])).reshape((-1,) + M.shape[-2:])
    A, B1, C, Wm = flat(A), flat(B1), flat(C), flat(Wm)
    radius = np.abs(np.linalg.eigvals(A)).max(axis=-1)
    h = radius * dt
    error, row, measured = _variance_error(A, B1, C, Wm, dt, h >= _TINY_STEP)
    error = np.where(measured | (h < _TINY_STEP), error, h**2 / 2)
    worst = int(np.argmax(error))
    if error[worst] <= WARN_ERROR:
        return
    at = _at((error > (MAX_ERROR if error[worst] > MAX_ERROR else WARN_ERROR)).reshape(shape))
    if measured[worst]:
        what = (f"the sampled road changes the variance of {names[row[worst]]} by {error[worst]:.3g}"
                f" ({error[worst]:.1%})")
        # the error grows about as dt^2
        better = dt * math.sqrt(WARN_ERROR / error[worst]) * 0.9
    else:
        what = (f"max|eig(A)| dt = {h[worst]:.3g} for a design without a steady state (not Hurwitz), "
                f"so the variance error may reach h^2/2 = {error[worst]:.1%}")
        better = WARN_STEP / radius[worst]
    if error[worst] > MAX_ERROR:
        raise ValueError(f"dt = {dt:g} s is too coarse: {what}, more than {MAX_ERROR:.0%}{at}; "
                         f"use dt <= about {better:.3g} s")
    warnings.warn(CoarseStepWarning(
        f"dt = {dt:g} s resolves the fast modes coarsely: {what}, more than {WARN_ERROR:.0%}{at}; "
        f"dt <= about {better:.3g} s keeps it below {WARN_ERROR:.0%}"), stacklevel=3)


def _output_names(closed_loop, outputs) -> tuple:
    if outputs is None:
        return tuple(closed_loop.outputs)
    names = (outputs,) if isinstance(outputs, str) else outputs
    try:
        names = tuple(names)
    except TypeError:
        raise TypeError(f"outputs must be output names (a sequence of str); got {type(outputs).__name__}") from None
    if not names or not all(isinstance(n, str) for n in names):
        raise TypeError(f"outputs must be a non-empty sequence of output names (str); got {outputs!r}")
    for n in names:
        closed_loop.model.output_index(n)  # names the unknown one
    return names


def _request(closed_loop, dt, steps, realisations, outputs) -> tuple:
    """A road simulation's checked request: (dt, steps, realisations, output names, their rows)."""
    if not closed_loop.outcome.ok:
        raise ValueError(f"closed_loop: the design failed{_at(closed_loop.outcome.failed)}; "
                         "simulate the members that succeeded")
    names = _output_names(closed_loop, outputs)
    return (_real_option("dt", dt), _count("steps", steps), _count("realisations", realisations), names,
            [closed_loop.model.output_index(n) for n in names])


def simulate_road(closed_loop, W, dt: float, steps: int, realisations: int = 1,
                  outputs=None, rng=None, progress=None) -> Simulation:
    """Simulate a :class:`~avabsorber.vehicle.design.ClosedLoop` on white road velocity.

    The road velocity is held over each step with variance W/dt
    (:func:`~avabsorber.vehicle.road.white_noise`), and the closed loop is
    advanced exactly (:func:`simulate_lti`).  Sampling white noise this way
    under-estimates the variance of a mode of frequency w by about
    (w dt)^2 / 12, and that of an output dominated by fast modes (the force
    of an LQR loop) by several times that.  The step is therefore judged by
    the error itself, for every output kept and every design: the variance
    c X_d c^T of the sampled recursion (X_d = Phi X_d Phi^T + Gamma (W/dt)
    Gamma^T) against the continuous c X_c c^T (A X_c + X_c A^T + B1 W B1^T
    = 0).  A relative error above ``WARN_ERROR`` = 1 % warns with
    :class:`CoarseStepWarning`; above ``MAX_ERROR`` = 10 % is refused.  A
    design without a continuous steady state (A not Hurwitz, e.g. undamped)
    is judged by h = max|eig(A)| dt with the bound h^2/2 instead (h above
    ``WARN_STEP`` = 0.141 warns, above ``MAX_STEP`` = 0.447 is refused).
    Both criteria are free of the units of the states and of time.  The
    paper's models at dt = 1e-3 s lose less than 0.5 %.

    Every loop is simulated with the exact delay of every road contact on
    the sampled road (a contact tau late receives its track's held samples
    shifted by tau exactly, :func:`~avabsorber.vehicle.delay.simulate_delayed_lti`;
    the road starts max(tau) + dt before t = 0), and an LQG loop with its
    sensor noises sampled the same way (variance V_noise/dt).  W is the
    intensity of the loop's road tracks.

    Parameters
    ----------
    closed_loop : ClosedLoop
        Batch shape S; every member must be a design that succeeded.
    W : float, array_like of shape broadcasting to S, or IntensityMatrix
        Two-sided intensity of the road velocity [m^2/s], e.g.
        :func:`avabsorber.vehicle.road.paper_intensity`.  A plain array is a
        scalar intensity per design; a matrix intensity of several
        disturbances is ``road.intensity_matrix(M)`` (shape (*S, q, q)).
    dt : float
        Step [s], finite and positive.
    steps : int
        Number of steps T, positive.
    realisations : int
        Road realisations R per design, positive.
    outputs : str or sequence of str, optional
        Output names to keep (all by default).
    rng : numpy Generator or seed
    progress : None, bool or callable(done, total)
        A progress bar of the steps: None (default) at a terminal or in a
        notebook once the run has taken a second, nothing otherwise; True or
        False force it on or off; a callable is called with (steps done,
        steps) instead.

    Returns
    -------
    Simulation
        Outputs of shape (*S, R, T).
    """
    from ..loop.closed_loop import ClosedLoop  # the loop imports h2 and the solvers; simulate stays light
    from ..roads.tracks import _trivial

    if not isinstance(closed_loop, ClosedLoop):
        raise TypeError(f"closed_loop must be a ClosedLoop (from design); got {type(closed_loop).__name__}")
    loop = closed_loop
    dt, steps, realisations, names, rows = _request(loop, dt, steps, realisations, outputs)
    _check_progress(progress)
    shape, q = loop.shape, loop.tracks.q
    Wm = _intensity(W, q, shape)  # checks W against the batch before any work
    C = loop.C[..., rows, :]
    kept = float(W) if np.ndim(W) == 0 and not isinstance(W, IntensityMatrix) else W
    if loop.B_noise is None and _trivial(loop.tracks):
        # independent roads, no noise: a scalar intensity per design needs no matrix factor
        judged_W = Wm if isinstance(W, IntensityMatrix) else np.broadcast_to(np.eye(q), Wm.shape)
        _check_step(loop.A, loop.B1, C, judged_W, dt, names)
        if isinstance(W, IntensityMatrix):  # correlated disturbances: one matrix per design, shared by its roads
            noise_W = IntensityMatrix(Wm[..., None, :, :])
        else:  # a scalar intensity per design: independent samples, scaled
            noise_W = Wm[..., :1, 0][..., None, :]
        d = white_noise(noise_W, dt, steps, shape + (realisations, q), rng)
        y, _ = simulate_lti(loop.A, loop.B1, C, d, dt, progress=progress)
        return Simulation(np.arange(steps) * dt, {n: y[..., i] for i, n in enumerate(names)}, d, kept, dt)
    from .delayed_simulation import simulate_delayed_lti
    from ..roads.tracks import RoadTracks

    B, tracks, full = loop._inputs(W)
    r, Q = tracks.r, tracks.q
    # the error is judged with the columns as independent inputs of unit intensity (free of W's size)
    _check_step(loop.A, B, C, np.broadcast_to(np.eye(r), shape + (r, r)), dt, names)
    pre = int(np.floor(tracks.delay.max(initial=0.0) / dt + 1e-9)) + 1 if loop.delayed else 0
    d = white_noise(IntensityMatrix(full[..., None, :, :]), dt, pre + steps, shape + (realisations, Q), rng)
    delays = RoadTracks(tracks.track, np.broadcast_to(tracks.delay, shape + (r,)))
    y = simulate_delayed_lti(loop.A, B, C, d, delays, dt, progress=progress)[..., pre:, :]
    return Simulation(np.arange(steps) * dt, {n: y[..., i] for i, n in enumerate(names)}, d[pre:, ..., :q], kept, dt)


def actuator_power(force, velocity) -> np.ndarray:
    """Mechanical power of an actuator, P = u (za' - zb') [W].

    Parameters
    ----------
    force : array_like
        Actuator force u [N], e.g. ``sim.outputs["actuator_force"]``.
    velocity : array_like
        Relative velocity of its ends [m/s], e.g. ``sim.outputs["actuator_velocity"]``;
        broadcasts against ``force``.

    Returns
    -------
    ndarray
        Their product, of the broadcast shape.
    """
    u = _array("force", force, 0)
    v = _array("velocity", velocity, 0)
    try:
        np.broadcast_shapes(u.shape, v.shape)
    except ValueError:
        raise ValueError(f"force {u.shape} and velocity {v.shape} must broadcast to one shape") from None
    return u * v  # of the broadcast shape, a writable array
