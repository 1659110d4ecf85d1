"""Nonlinear simulation of a closed loop: stops, lift-off, asymmetric dampers, actuator limits, semi-active dampers.

The linear loop is the design model; this simulation is the judge.  The
plant is the model's nonlinear form about its static equilibrium (the Lur'e
form of the generated ``nonlinear_matrices``: the linear model plus the
correction forces phi of its stops, tyre contacts and asymmetric dampers,
each a force pair between two nodes),

    z' = A z + B1 d + B_u (u + G z) + B_phi phi(e, v),    e = C_e x,  v = C_v x + D_v d,
    y  = C z + D (u + G z) + D_phi phi,

with z the loop's states (the plant's x first, then any controller states),
A, B1, C the linear loop (u = -G z gives it back exactly) and u the force
the actuators apply: the controller's command u_c = -G z passed through the
limits of the layout,

- an active actuator (``lqr``, ``lqg``, ``shaped``, ``preview``):
  saturation |u| <= F_max and, where the layout gives a time constant tau,
  a first-order lag F' = (sat(u_c) - F) / tau (a state per actuator),
  rate-limited to |F'| <= r where it gives a rate;
- a semi-active damper (``skyhook``, ``groundhook``, ``hybrid``,
  ``clipped_optimal``; the actuator of a ``SemiActive`` part, in parallel
  with its damper of damping c_nom): the command clipped to the forces the
  damper can give, so that its total force -c_nom v + u is -c v with c in
  [c_min, c_max] (dissipative only: see
  :func:`~avabsorber.vehicle.designs.semi_active.semi_active_force`);
- ``passive``: u = 0.

Gravity: the states are deviations from the static equilibrium, so a
tyre lifts off at its static load: its contact force is
-k (e_s + e) clipped at zero, e_s the element's static deflection from
:func:`~avabsorber.vehicle.limits.static_equilibrium`; stop gaps are measured
from the static position (the ride height).

Method: the batched Dormand-Prince integrator of :mod:`avabsorber.numerics.ode`,
every member (design x road) with its own step, steps ending at the road's
samples (the road velocity is linear between them, as the linear
simulation's first-order hold, and delayed exactly per contact), every
switching surface (a stop's touch, a lift-off, a damper's change of
direction, a saturation, a semi-active clip) located by the dense output
and the step restarted there.  With no surface crossed the run equals the
linear simulation (:func:`~avabsorber.vehicle.transient.simulate_profile`)
to the integrator's tolerance (the tests: 1e-10); with crossings it equals
SciPy's ``solve_ivp`` with events (the tests: 1e-6).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from ...numerics._checks import _array, _real_option
from ...numerics._progress import _check_progress, _progress
from ...numerics.ode import integrate
from ..models.nonlinear import nonlinear_values
from ..models.actuator_forces import _actuator_rate, _saturate, _semi_active_force, _semi_active_range
from ..loop.closed_loop import SEMI_ACTIVE_LAWS
from ..roads.profiles import RoadInput
from .iso2631 import signal_rms
from .limits import G, static_equilibrium
from .transient import Transient, _check_road_speed, _closed_loop, _loop_track_names, _output_names, _tracks, vdv

__all__ = ["SEMI_ACTIVE_CONTROLS", "NonlinearRun", "simulate_nonlinear"]

# The designs whose force a semi-active damper gives (clipped to its quadrants); any other active design
# drives a force actuator with the layout's limits.
SEMI_ACTIVE_CONTROLS = SEMI_ACTIVE_LAWS


@dataclass(frozen=True)
class NonlinearRun(Transient):
    """A nonlinear simulation of designs over one road: the outputs, forces and events, and their measures.

    Its attributes beyond :class:`~avabsorber.vehicle.transient.Transient`'s are these.

    Attributes
    ----------
    state : ndarray, shape (*S, T, N)
        The loop's states at the samples (deviations from static equilibrium).
    command, force : ndarray, shape (*S, T, m)
        The controller's command u_c = -G z and the force the actuators apply [N].
    actuator_velocity : ndarray, shape (*S, T, m)
        The relative velocity of each actuator's ends [m/s] (its power is force x velocity).
    elements : tuple of str
        The nonlinear elements, with ``kinds`` ("stop", "contact", "damper").
    element_force : ndarray, shape (*S, T, J)
        The force of each element on its first end [N]: a stop's force, a
        contact's total load (compression positive, zero when lifted off),
        an asymmetric damper's correction to its linear force.
    events : dict
        {surface name: (member index array (k, len(S)), time (k,), direction (k,))}
        every crossing located, direction +1 into the surface's engaged side
        (a stop touching, a tyre lifting off, a force reaching its limit).
    engaged_at_start : dict
        {surface name: bool array of shape S}.
    limits : dict
        {actuator: F_max [N]} of the force limits applied (active designs).
    steps : ndarray, shape S
        Accepted steps of each member.
    """

    state: np.ndarray = field(default=None, repr=False)
    command: np.ndarray = field(default=None, repr=False)
    force: np.ndarray = field(default=None, repr=False)
    actuator_velocity: np.ndarray = field(default=None, repr=False)
    actuators: tuple = ()
    elements: tuple = ()
    kinds: tuple = ()
    element_force: np.ndarray = field(default=None, repr=False)
    events: dict = field(default_factory=dict, repr=False)
    engaged_at_start: dict = field(default_factory=dict, repr=False)
    limits: dict = field(default_factory=dict)
    steps: np.ndarray = field(default=None, repr=False)

    @property
    def shape(self) -> tuple:
        return self.state.shape[:-2]

    def _engaged_time(self, surface: str) -> tuple:
        """(time on the engaged side [s], number of entries), each of shape S, from the located crossings."""
        members, times, directions = self.events[surface]
        start = np.array(self.engaged_at_start[surface], dtype=bool)
        t0, t1 = float(self.t[0]), float(self.t[-1])
        total = np.zeros(self.shape)
        count = np.zeros(self.shape, dtype=int)
        since = np.where(start, t0, np.nan)
        order = np.lexsort((times,) + tuple(members[:, k] for k in range(members.shape[1] - 1, -1, -1)))
        for i in order:
            idx = tuple(members[i])
            if directions[i] > 0:
                count[idx] += 1
                since[idx] = times[i]
            elif not np.isnan(since[idx]):
                total[idx] += times[i] - since[idx]
                since[idx] = np.nan
        open_ = ~np.isnan(since)
        total[open_] += t1 - since[open_]
        return total, count

    def lift_off(self) -> dict:
        """{contact: (time off the road [s], number of lift-offs)}, each of shape S, from the located events."""
        return {name: self._engaged_time(name) for name, kind in zip(self.elements, self.kinds) if kind == "contact"}

    def stop_contacts(self) -> dict:
        """{stop: (number of contacts, peak stop force [N] at the samples)}, each of shape S."""
        out = {}
        for j, (name, kind) in enumerate(zip(self.elements, self.kinds)):
            if kind == "stop":
                out[name] = (self._engaged_time(name)[1], np.abs(self.element_force[..., j]).max(axis=-1))
        return out

    def time_at_limit(self) -> dict:
        """{actuator: time [s] it was saturated}, each of shape S: its command beyond the force limit (with a
        lag, the lag's input clipped there; the force itself follows it with the lag) or, for a semi-active
        damper, beyond the forces the damper can give (clipped)."""
        return {a: self._engaged_time(f"{a}_limit")[0] for a in self.actuators if f"{a}_limit" in self.events}

    def power(self) -> np.ndarray:
        """P = u v of every actuator [W], shape (*S, T, m): positive when it puts energy in."""
        return self.force * self.actuator_velocity

    def measures(self, *, acceleration: str | None = None, weighting: str = "Wk") -> dict:
        """What a ride engineer reads off, {measure: array of shape S}.

        ``aw_<acc>`` (ISO 2631-1 weighted r.m.s. of the run) and ``vdv_<acc>``
        (of the weighted acceleration) of the comfort acceleration, the peak
        of every travel output, per contact ``min_load_<c>``,
        ``lift_off_time_<c>`` and ``lift_offs_<c>``, per stop
        ``stop_contacts_<s>`` and ``peak_stop_force_<s>``, per actuator
        ``time_at_limit_<u>`` (the time it was saturated: :meth:`time_at_limit`), ``peak_power_<u>``, ``mean_power_<u>``
        (the mean of u v) and ``energy_<u>`` (the integral of |u v|, the
        energy an actuator that cannot recover it spends).
        """
        out = {}
        if acceleration is None:
            comfort = [n for n in self.outputs if self.roles.get(n) == "comfort"]
            acceleration = comfort[0] if comfort else None
        if acceleration is not None:
            a = self.output(acceleration)
            out[f"aw_{acceleration}"] = signal_rms(a, self.dt, weighting)
            out[f"vdv_{acceleration}"] = vdv(a, self.dt, weighting=weighting)
        for name in self.outputs:
            if self.roles.get(name) == "travel":
                out[f"max_{name}"] = self.peak(name)
        for j, (name, kind) in enumerate(zip(self.elements, self.kinds)):
            if kind == "contact":
                off, count = self._engaged_time(name)
                out[f"min_load_{name}"] = self.element_force[..., j].min(axis=-1)
                out[f"lift_off_time_{name}"], out[f"lift_offs_{name}"] = off, count
            elif kind == "stop":
                out[f"stop_contacts_{name}"] = self._engaged_time(name)[1]
                out[f"peak_stop_force_{name}"] = np.abs(self.element_force[..., j]).max(axis=-1)
        P = self.power()
        for i, a in enumerate(self.actuators):
            if f"{a}_limit" in self.events:
                out[f"time_at_limit_{a}"] = self._engaged_time(f"{a}_limit")[0]
            out[f"peak_power_{a}"] = np.abs(P[..., i]).max(axis=-1)
            out[f"mean_power_{a}"] = _trapezoid(P[..., i], self.dt) / (self.t[-1] - self.t[0])
            out[f"energy_{a}"] = _trapezoid(np.abs(P[..., i]), self.dt)
        return out


def _trapezoid(y: np.ndarray, dt: float) -> np.ndarray:
    return dt * (y.sum(axis=-1) - (y[..., 0] + y[..., -1]) / 2)


# --------------------------------------------------------------------------- the loop's inputs

def _input_maps(loop, B2, D, Bf, Df) -> tuple:
    """(B_u, D_u, B_phi, D_phi): how the applied forces u and the element forces phi enter the loop.

    B_u, B_phi (*S, N, .) act on the loop's states, D_u, D_phi (*S, p, .) on its outputs.  The plant's
    own rows are B2, Bf (and D, Df); a controller state sees a force through what it reads: an LQG
    filter the sensors (it knows the u it applies, not phi), a shaped design's weighting filter its
    acceleration, a preview filter the road only.
    """
    control, n, N = loop.control, loop.model.n, loop.A.shape[-1]
    shape = loop.shape
    wide = lambda M: np.broadcast_to(M, shape + np.shape(M)[-2:])
    B2, D, Bf, Df = (wide(M) for M in (B2, D, Bf, Df))
    zeros = lambda M: np.zeros(shape + (N - n, M.shape[-1]))
    if N == n:
        return B2, D, Bf, Df
    if control == "shaped":
        from .iso2631 import append_weighting

        row = loop.model.output_index(loop.controller.output)
        A, _, _, C, _ = loop.plant
        _, B_u, _, D_u = append_weighting(wide(A), B2, wide(C), row, loop.controller.weighting, D=D)
        _, B_phi, _, D_phi = append_weighting(wide(A), Bf, wide(C), row, loop.controller.weighting, D=Df)
        return B_u, D_u, B_phi, D_phi
    if control == "preview":
        return (np.concatenate([B2, zeros(B2)], axis=-2), D, np.concatenate([Bf, zeros(Bf)], axis=-2), Df)
    if control == "lqg":
        L = loop.controller.L
        Df_m = _sensor_force_rows(loop, Bf, Df)
        if N == 2 * n and not loop.delayed:  # z = (x, e), e = x - x_hat: u cancels in e, phi does not
            return (np.concatenate([B2, np.zeros_like(B2)], axis=-2), D,
                    np.concatenate([Bf, Bf - L @ Df_m], axis=-2), Df)
        B2a = np.concatenate([B2, np.zeros(shape + (N - 2 * n, B2.shape[-1]))], axis=-2)
        return (np.concatenate([B2, B2a], axis=-2), D, np.concatenate([Bf, L @ Df_m], axis=-2), Df)
    raise ValueError(f"simulate_nonlinear: a {control!r} loop has controller states the nonlinear simulation "
                     "cannot drive")


def _sensor_force_rows(loop, Bf, Df) -> np.ndarray:
    """D_phi of the LQG sensors: how the element forces reach each measured signal (y_m = C_m x + D_m u + .)."""
    from ..designs.lqg import sensor_matrices

    sensors = loop.controller.sensor_spec
    return sensor_matrices(loop.model, sensors, forces=(Bf, Df), **loop.params)[2]


# --------------------------------------------------------------------------- the members' data

@dataclass(frozen=True)
class _Members:
    """Everything a right-hand side needs, one row per member (design x road), flattened.

    The linear maps are stacked so that an evaluation is two batched products:
    [e; v; v_u; u_c] = L [z; d] and z' = R [z; d; u - u_c; phi], u_c = -G z.
    """

    L: np.ndarray      # (M, 2J + 2m, N + r): [Ce 0 0; Cv 0 Dv; Ca 0 Da; -G 0] (plant states, controller states, d)
    R: np.ndarray      # (M, N, N + r + m + J): [A, B1, B_u, B_phi]
    e_static: np.ndarray  # (M, J)
    design: np.ndarray    # (M,) the design (flat index into S) of each member
    F_max: np.ndarray  # (M, m), inf where unlimited
    tau: np.ndarray    # (M, m), 1 where no lag (unused)
    rate: np.ndarray   # (M, m), inf where no rate limit
    semi: np.ndarray   # (m,) bool: the actuator is a semi-active damper's
    c_nom: np.ndarray  # (M, m)
    c_min: np.ndarray  # (M, m)
    c_max: np.ndarray  # (M, m)
    road: np.ndarray   # (R * T * q,) road velocity samples, flat
    T: int
    q: int
    track: np.ndarray  # (r,) the track of each column
    delay: np.ndarray  # (M, r)
    which_road: np.ndarray  # (M,) the road of each member
    dt: float
    n: int
    N: int
    J: int
    lag: bool


# the per-member arrays, gathered for a subset of the members
_PART = ("e_static", "design", "F_max", "tau", "rate", "c_nom", "c_min", "c_max", "delay", "which_road")


def _road_at(mb: _Members, table: np.ndarray, t: np.ndarray, part: dict) -> np.ndarray:
    """d (M_a, r): each column's track at t - tau, linear between samples, zero before the start.

    ``table`` (R T q, 2) holds each sample and the step to the next one (one gather for both);
    ``part`` the rows' flat index of their track's first sample (``base``) and their delays.
    """
    s = t[:, None] - part["delay"] if part["delayed"] else t[:, None]  # (M_a, r)
    f = s / mb.dt
    # truncation is the floor where s >= 0 (no delay: t >= t[0] = 0); where s < 0 the result is zeroed
    k = f.astype(np.intp)
    if part["delayed"]:
        np.clip(k, 0, mb.T - 2, out=k)
    else:
        np.minimum(k, mb.T - 2, out=k)
    w = f - k
    if part["delayed"]:
        np.clip(w, 0.0, 1.0, out=w)
    else:
        np.minimum(w, 1.0, out=w)
    at = k * mb.q + part["base"]  # flat index of sample k of each column's track (r columns, one s without delay)
    lo_step = table[at]  # (M_a, r, 2)
    d = w * lo_step[..., 1]
    d += lo_step[..., 0]
    return np.where(s < 0, 0.0, d) if part["delayed"] else d


class _MatVec:
    """y = M x for a stack of small matrices M (M, p, k), one per member, split by what the members share.

    Columns zero in every member are dropped; the rows the same in every member are one product with the
    shared block (x @ M_shared^T, the members' own rows zero there), the others one einsum over the
    members' own rows, written into their places (a batched matmul of tiny matrices, or a concatenation
    and a permutation of the columns, costs more than either).  The shared product is BLAS's: a member's
    result may differ in its last bits with its place in the batch (an einsum that would not costs 12x).
    """

    def __init__(self, M: np.ndarray) -> None:
        self.cols = np.flatnonzero((M != 0).any(axis=(0, 1)))
        Mc = M[:, :, self.cols]
        shared = (Mc == Mc[:1]).all(axis=(0, 2))
        self.own_rows = [int(i) for i in np.flatnonzero(~shared)]
        self.any_shared = bool(shared.any())
        self.dense_cols = np.array_equal(self.cols, np.arange(M.shape[2]))
        self.shared = np.ascontiguousarray(np.where(shared[:, None], Mc[0], 0.0).T)  # (k', p)
        self.own = np.ascontiguousarray(Mc[:, self.own_rows])                        # (M, p_o, k')

    def part(self, mem: np.ndarray | None) -> np.ndarray:
        """The members' own rows, for a subset of the members (None: all)."""
        return self.own if mem is None else self.own[mem]

    def __call__(self, x: np.ndarray, own: np.ndarray) -> np.ndarray:
        if not self.dense_cols:
            x = x[:, self.cols]
        if not self.own_rows:
            return x @ self.shared
        y_own = np.einsum("mij,mj->mi", own, x, optimize=False)
        if not self.any_shared:
            return y_own
        y = x @ self.shared
        for j, i in enumerate(self.own_rows):
            y[:, i] = y_own[:, j]
        return y


class _System:
    """The right-hand side and the switching functions of the members (see the module docstring)."""

    def __init__(self, laws: tuple, members: _Members, surfaces: tuple) -> None:
        self.forces, self.switches = laws
        self.members, self.surfaces = members, surfaces
        mb = members
        self.M = mb.L.shape[0]
        self.Lmv, self.Rmv = _MatVec(mb.L), _MatVec(mb.R)
        # the laws' parameters are per design: the members are the designs in order when there is one road
        self.identity = np.array_equal(mb.design, np.arange(self.M))
        self.delayed = bool((mb.delay != 0).any())
        table = np.zeros((mb.road.size, 2))
        table[:, 0] = mb.road
        table[:-mb.q, 1] = mb.road[mb.q:] - mb.road[:-mb.q]
        self.table = table
        self.base = mb.which_road[:, None] * (mb.T * mb.q) + mb.track  # (M, r)
        self.limited = bool(np.isfinite(mb.F_max).any())
        self.rate_limited = bool(np.isfinite(mb.rate).any())
        self.any_semi = bool(mb.semi.any())
        self._mem = self._part_of = None
        self._last = None  # (t, X, mem, result) of the last evaluation

    def _part(self, mem: np.ndarray) -> dict:
        """The members' data for the rows ``mem`` (the integrator passes one array while its active set
        stays the same: gathered once per active set)."""
        if mem is self._mem:
            return self._part_of
        mb = self.members
        full = mem.size == self.M and mem[0] == 0 and mem[-1] == self.M - 1
        rows = None if full else mem
        part = {k: getattr(mb, k) if full else getattr(mb, k)[mem] for k in _PART}
        part["rows"], part["L_own"] = rows, self.Lmv.part(rows)  # R_own when the rhs first needs it
        part["base"] = self.base if full else self.base[mem]
        part["delayed"] = self.delayed
        part["law_members"] = None if full and self.identity else part["design"]
        self._mem, self._part_of = mem, part
        return part

    def _evaluate(self, t, X, mem) -> tuple:
        # the integrator evaluates the events at the point of the step's last stage: the same arrays,
        # not modified in between, so that evaluation is reused
        last = self._last
        if last is not None and last[0] is t and last[1] is X and last[2] is mem:
            return last[3]
        mb = self.members
        part = self._part(mem)
        N, J, m = mb.N, mb.J, mb.semi.size
        z, F = X[:, :N], X[:, N:]
        d = _road_at(mb, self.table, t, part)
        ev = self.Lmv(np.concatenate([z, d], axis=-1), part["L_own"])
        e, v, v_a, u_c = ev[:, :J], ev[:, J:2 * J], ev[:, 2 * J:2 * J + m], ev[:, 2 * J + m:]
        phi = self.forces(e, v, part["e_static"], part["law_members"], False)[0] if J else e
        if mb.lag:
            u = F
        elif self.limited:
            u = _saturate(u_c, part["F_max"])
        else:
            u = u_c
        if self.any_semi:
            u = np.where(mb.semi, _semi_active_force(u_c, v_a, part["c_nom"], part["c_min"], part["c_max"]), u)
        out = part, z, F, d, e, v, phi, u_c, u, v_a
        self._last = (t, X, mem, out)
        return out

    def at_samples(self, t: np.ndarray, X: np.ndarray) -> tuple:
        """:meth:`_evaluate` of every member at every sample, rows member-major (M T, .): one evaluation of
        all the members per sample (their data gathered once), not one of M T rows (a gather per row).

        F, d and v (which the run does not report) are None; z is read off X.
        """
        M, Tn, N = X.shape[0], X.shape[1], self.members.N
        every = np.arange(M)
        wanted = (4, 6, 7, 8, 9)  # e, phi, u_c, u, v_a of _evaluate's tuple
        columns = [[r[k] for k in wanted] for r in (self._evaluate(np.full(M, t[j]), X[:, j], every)
                                                     for j in range(Tn))]
        e, phi, u_c, u, v_a = (np.stack(c, axis=1).reshape((M * Tn,) + c[0].shape[1:]) for c in zip(*columns))
        part = self._part(every)
        rows = {k: np.repeat(part[k], Tn, axis=0) for k in ("e_static", "design")}
        return rows, X[:, :, :N].reshape(M * Tn, N), None, None, e, None, phi, u_c, u, v_a

    def rhs(self, t, X, mem) -> np.ndarray:
        part, z, F, d, _, _, phi, u_c, u, _ = self._evaluate(t, X, mem)
        own = part.get("R_own")
        if own is None:
            own = part["R_own"] = self.Rmv.part(part["rows"])
        dz = self.Rmv(np.concatenate([z, d, u - u_c, phi], axis=-1), own)
        if not self.members.lag:
            return dz
        target = _saturate(u_c, part["F_max"]) if self.limited else u_c
        dF = _actuator_rate(F, target, part["tau"], part["rate"] if self.rate_limited else None)
        if self.any_semi:
            dF = np.where(self.members.semi, 0.0, dF)
        return np.concatenate([dz, dF], axis=-1)

    def events(self, t, X, mem) -> np.ndarray:
        part, z, F, d, e, v, phi, u_c, u, v_a = self._evaluate(t, X, mem)
        columns = []
        if e.shape[-1]:
            columns.append(self.switches(e, v, part["e_static"], part["law_members"]))
        for kind, i in self.surfaces:
            if kind == "limit":
                columns.append((np.abs(u_c[:, i]) - part["F_max"][:, i])[:, None])
            elif kind == "rate":
                target = np.clip(u_c[:, i], -part["F_max"][:, i], part["F_max"][:, i])
                columns.append((np.abs(target - F[:, i]) / part["tau"][:, i] - part["rate"][:, i])[:, None])
            elif kind == "direction":
                columns.append(v_a[:, i:i + 1])
            else:  # "clip": positive where the command lies outside what the damper can give
                lo, hi = _semi_active_range(v_a[:, i], part["c_nom"][:, i], part["c_min"][:, i], part["c_max"][:, i])
                columns.append(np.maximum(u_c[:, i] - hi, lo - u_c[:, i])[:, None])
        return np.concatenate(columns, axis=-1) if columns else np.zeros((X.shape[0], 0))


# --------------------------------------------------------------------------- the simulation

def _nonlinear_values(model, values, shape: tuple) -> dict:
    """The nonlinear parameters: the layout's documented defaults, replaced by ``values``, broadcast to S."""
    info = model.nonlinear
    if values is None:
        values = {}
    if not isinstance(values, Mapping):
        raise TypeError(f"values must be a mapping {{nonlinear parameter: value}}; got {type(values).__name__}")
    unknown = sorted(set(values) - set(info.parameters))
    if unknown:
        known = ", ".join(info.parameters) or "none"
        raise KeyError(f"values: {model.name} has no nonlinear parameter {', '.join(map(repr, unknown))}; "
                       f"its nonlinear parameters are {known}")
    out = {}
    for name, given in nonlinear_values(info, values).items():
        value = _array(f"values[{name!r}]", given, 0)
        if not np.isfinite(value).all():
            raise ValueError(f"values[{name!r}] must be finite; got {value!r}")
        try:
            out[name] = np.broadcast_to(value, shape)
        except ValueError:
            raise ValueError(f"values[{name!r}] of shape {value.shape} does not broadcast against the designs' "
                             f"batch {shape}") from None
    return out


def _selected(info, elements) -> list:
    """Indices of the nonlinear elements simulated: all (True), none (False) or those named."""
    if elements is True:
        return list(range(len(info.names)))
    if elements is False:
        return []
    names = (elements,) if isinstance(elements, str) else tuple(elements)
    for name in names:
        if name not in info.names:
            raise ValueError(f"elements: no nonlinear element {name!r}; the model's are {', '.join(info.names)}")
    return [j for j, name in enumerate(info.names) if name in names]


def simulate_nonlinear(closed_loop, road, *, elements=True, limits: bool = True, values: Mapping | None = None,
                       outputs=None, tracks=None, g: float = G, rtol: float = 1e-8, atol: float = 1e-12,
                       x0=None, progress=None) -> NonlinearRun:
    """Simulate designs with the model's nonlinear elements and actuator limits (see the module docstring).

    Parameters
    ----------
    closed_loop : ClosedLoop
        Batch shape S of designs that succeeded (any control).
    road : RoadInput or sequence of RoadInput
        One road, or R roads on the same time grid (realisations, events):
        the run's shape is then (*S, R).
    elements : bool or sequence of str
        The nonlinear elements simulated (all by default; False: none, the
        linear plant).
    limits : bool
        Apply the actuators' limits: an active actuator's force limit, lag
        and rate limit, a semi-active damper's quadrants.  False: ideal
        actuators that give the force commanded (a semi-active law then runs
        as its ideal two-sided damper, the linear loop's).
    values : mapping, optional
        Nonlinear parameters (gaps, stop stiffnesses, force limits, ...) that
        replace the layout's defaults (``model.nonlinear.defaults``); arrays
        broadcast against S.
    outputs, tracks, x0 :
        As :func:`~avabsorber.vehicle.transient.simulate_profile`.
    g : float
        Gravity [m/s^2] for the static loads.
    rtol, atol : float
        The integrator's tolerances (relative, and absolute in the states' units).
    progress : None, bool or callable(done, total)
        A progress bar of the time samples every member has reached: None
        (default) at a terminal or in a notebook once the run has taken a
        second, nothing otherwise; True or False force it on or off; a
        callable is called with (samples done, samples) instead.

    Returns
    -------
    NonlinearRun
    """
    loop = _closed_loop(closed_loop)
    model = loop.model
    roads = [road] if isinstance(road, RoadInput) else list(road) if isinstance(road, (list, tuple)) else None
    if not roads or not all(isinstance(r, RoadInput) for r in roads):
        raise TypeError(f"road must be a RoadInput (from avabsorber.vehicle.profiles) or a sequence of them; "
                        f"got {type(road).__name__}")
    t = roads[0].t
    if any(r.t.shape != t.shape or r.dt != roads[0].dt for r in roads[1:]):
        raise ValueError("road: the roads of one run must share their time grid (the same dt and duration)")
    if loop.params is None:
        raise ValueError("closed_loop: the loop does not record the parameters it was designed at; make it with "
                         "design()")
    for rd in roads:
        _check_road_speed(loop, rd)
    if not isinstance(limits, (bool, np.bool_)):
        raise TypeError(f"limits must be True (the layout's actuator limits) or False (ideal actuators); "
                        f"got {limits!r}")
    g = _real_option("g", g)
    rtol, atol = _real_option("rtol", rtol), _real_option("atol", atol)
    _check_progress(progress)
    names = _output_names(loop, outputs)
    chosen = _tracks(roads[0], _loop_track_names(loop), tracks)
    info = model.nonlinear
    S, R, n, N, m = loop.shape, len(roads), model.n, loop.A.shape[-1], model.m
    nl = _nonlinear_values(model, values, S)
    keep = _selected(info, elements)
    Bf, Df, Ce, Cv, Dv = model.nonlinear_matrices(**loop.params)
    Ca, Da = model.actuator_rates(**loop.params)
    e_static = np.einsum("...ji,...i->...j", Ce, static_equilibrium(loop, g).state)
    Bf, Df, e_static = Bf[..., keep], Df[..., keep], e_static[..., keep]
    Ce, Cv, Dv = Ce[..., keep, :], Cv[..., keep, :], Dv[..., keep, :]
    A, B1, B2, C, D = loop.plant
    B_u, D_u, B_phi, D_phi = _input_maps(loop, B2, D, Bf, Df)

    control = loop.control
    semi = np.zeros(m, dtype=bool)
    F_max, tau, rate = np.full(S + (m,), np.inf), np.zeros(S + (m,)), np.full(S + (m,), np.inf)
    c_nom, c_min, c_max = np.zeros(S + (m,)), np.zeros(S + (m,)), np.zeros(S + (m,))
    if control in SEMI_ACTIVE_CONTROLS and limits:
        ranges = {a: (lo, hi) for a, _, lo, hi in info.semi_active}
        for unit in loop.controller.semi_active:
            if unit.actuator not in ranges:
                raise ValueError(f"{model.name}: the layout gives actuator {unit.actuator!r} no semi-active damping "
                                 "range (a SemiActive part with c_min and c_max), so its damper's force cannot be "
                                 "clipped; add one to the layout and regenerate")
            i = model.controls.index(unit.actuator)
            semi[i] = True
            c_nom[..., i] = np.broadcast_to(np.asarray(loop.params[unit.damper], dtype=float), S)
            lo, hi = ranges[unit.actuator]
            c_min[..., i], c_max[..., i] = nl[lo], nl[hi]
            if np.any(nl[lo] < 0) or np.any(nl[hi] < nl[lo]):
                raise ValueError(f"values: the semi-active damper of {unit.actuator!r} needs 0 <= {lo} <= {hi} (its "
                                 f"damping range, N*s/m); got {lo} = {float(np.min(nl[lo])):g}, "
                                 f"{hi} = {float(np.min(nl[hi])):g}")
    elif control not in SEMI_ACTIVE_CONTROLS and control != "passive" and limits:
        for actuator, force, time_constant, rate_limit in info.actuator_limits:
            i = model.controls.index(actuator)
            if force:
                F_max[..., i] = nl[force]
            if time_constant:
                tau[..., i] = nl[time_constant]
            if rate_limit:
                rate[..., i] = nl[rate_limit]
    if (tau < 0).any() or (rate <= 0).any():
        raise ValueError("values: an actuator's time constant must be nonnegative (0: no lag) and its rate limit "
                         "positive")
    lag = bool((tau > 0).any())
    if lag and not ((tau > 0) | semi).all():
        raise ValueError("values: a lag must be given to every active actuator or none (a time constant of 0 "
                         "is no lag)")

    # flatten members: design-major, road-minor
    D_count = int(np.prod(S, dtype=int))
    M = D_count * R
    flat = lambda X: np.repeat(np.broadcast_to(X, S + np.shape(X)[len(S):]).reshape(
        (D_count,) + np.shape(X)[len(S):]), R, axis=0)
    wide = lambda X: np.broadcast_to(X, S + np.shape(X)[-2:])
    J, r = Ce.shape[-2], loop.B1.shape[-1]
    L = np.zeros(S + (2 * J + 2 * m, N + r))
    rm = Dv.shape[-1]  # the model's road columns (a preview loop's extra ones feed its filter only)
    L[..., :J, :n], L[..., J:2 * J, :n], L[..., J:2 * J, N:N + rm] = wide(Ce), wide(Cv), wide(Dv)
    L[..., 2 * J:2 * J + m, :n], L[..., 2 * J:2 * J + m, N:N + rm] = wide(Ca), wide(Da)
    L[..., 2 * J + m:, :N] = -np.broadcast_to(loop.G, S + (m, N))
    Rmat = np.concatenate([wide(loop.A), wide(loop.B1), wide(B_u), wide(B_phi)], axis=-1)
    road_samples = np.stack([np.stack([rd.track(c)[1] for c in chosen], axis=-1) for rd in roads])  # (R, T, q)
    members = _Members(
        L=flat(L), R=flat(Rmat), e_static=flat(np.broadcast_to(e_static, S + (J,))),
        design=np.repeat(np.arange(D_count), R), F_max=flat(F_max), tau=flat(np.where(tau > 0, tau, 1.0)),
        rate=flat(rate), semi=semi, c_nom=flat(c_nom), c_min=flat(c_min), c_max=flat(c_max),
        road=road_samples.reshape(-1), T=road_samples.shape[1], q=road_samples.shape[2],
        track=np.asarray(loop.tracks.track), delay=flat(np.broadcast_to(loop.tracks.delay, S + (r,))),
        which_road=np.tile(np.arange(R), D_count), dt=roads[0].dt, n=n, N=N, J=J, lag=lag)
    surfaces, labels = [], [info.names[j] for j in keep]
    for i, a in enumerate(model.controls):
        if semi[i]:
            surfaces += [("direction", i), ("clip", i)]
            labels += [f"{a}_direction", f"{a}_limit"]
        elif control != "passive" and np.isfinite(F_max[..., i]).any():
            surfaces.append(("limit", i))
            labels.append(f"{a}_limit")
            if lag and np.isfinite(rate[..., i]).any():
                surfaces.append(("rate", i))
                labels.append(f"{a}_rate_limit")
    # the element laws do not read the actuators' limits: a lag of 0 (none) reaches them as its default
    lags = {lim[2] for lim in info.actuator_limits if lim[2]}
    laws_values = {k: (info.defaults[k] if k in lags and not np.all(v > 0) else v) for k, v in nl.items()}
    values = {k: np.broadcast_to(np.asarray(v, dtype=float), S) for k, v in loop.params.items()} | laws_values
    forces, switches = model.element_laws(**values)
    if len(keep) == info.J:  # every element: the laws as bound
        laws = (forces, switches)
    else:
        laws = (lambda e_, v_, s_, mem_, *more: tuple(
                    x if x is None else x[..., keep]
                    for x in forces(*(_widen_elements(a_, keep, info.J) for a_ in (e_, v_, s_)), mem_, *more)),
                lambda e_, v_, s_, mem_: switches(*(_widen_elements(a_, keep, info.J) for a_ in (e_, v_, s_)),
                                                  mem_)[..., keep])
    system = _System(laws, members, tuple(surfaces))
    N_aug = N + (m if lag else 0)
    X0 = np.zeros((M, N_aug))
    if x0 is not None:
        start = _array("x0", x0, 1)
        if start.shape[-1] != N:
            raise ValueError(f"x0 must give the loop's {N} states ({', '.join(loop.state_names)}) last; got shape "
                             f"{start.shape}")
        X0[:, :N] = flat(start)
    with _progress(progress, t.shape[0], "simulate_nonlinear", "sample") as bar:
        result = integrate(system.rhs, t, X0, events=system.events if labels else None, rtol=rtol, atol=atol,
                           report=bar.to)
    X = result.x  # (M, T, N_aug)
    # the outputs, forces and element loads at the samples, from the states (exact: algebraic in them)
    Tn = t.shape[0]
    part, z, F, d, e, v, phi, u_c, u, v_a = system.at_samples(t, X)
    rows = [loop.output_index(nm) for nm in names]
    # per member over its samples: the matrices are not repeated per sample
    per = lambda Mx, a: np.matmul(a.reshape(M, Tn, -1),
                                  np.swapaxes(flat(np.broadcast_to(Mx, S + Mx.shape[-2:])[..., rows, :]), -1, -2)
                                  ).reshape(M * Tn, -1)
    y = per(loop.C, z) + per(D_u, u - u_c) + per(D_phi, phi)
    shape = S + ((R,) if not isinstance(road, RoadInput) else ())
    back = lambda Y: Y.reshape(shape + Y.shape[1:])
    kinds = tuple(info.kinds[j] for j in keep)
    loads = _element_loads(info, keep, e, phi, members, laws[0], Tn)
    events, start = _event_log(result, labels, shape, system, t, X0)
    roles = getattr(model, "output_roles", {})
    return NonlinearRun(
        t, {nm: back(y[:, i].reshape(M, Tn)) for i, nm in enumerate(names)}, roads[0], "foh", chosen,
        {nm: roles.get(nm, "none") for nm in names},
        state=back(X[..., :N]), command=back(u_c.reshape(M, Tn, m)), force=back(u.reshape(M, Tn, m)),
        actuator_velocity=back(v_a.reshape(M, Tn, m)), actuators=tuple(model.controls),
        elements=tuple(info.names[j] for j in keep), kinds=kinds, element_force=back(loads.reshape(M, Tn, -1)),
        events=events, engaged_at_start=start,
        limits={a: F_max[..., i] for i, a in enumerate(model.controls) if np.isfinite(F_max[..., i]).any()},
        steps=result.steps.reshape(shape))


def _widen_elements(a: np.ndarray, keep: list, J: int) -> np.ndarray:
    """Rows over the elements kept, widened to all J of the model (zeros for those left out)."""
    out = np.zeros(a.shape[:-1] + (J,))
    out[..., keep] = a
    return out


def _element_loads(info, keep, e, phi, members: _Members, forces, samples: int) -> np.ndarray:
    """The force each element reports: a contact's total load (>= 0), a stop's force, a damper's correction.

    A contact's load is k max(-(e_s + e), 0) = phi - k (e_s + e), k its spring's stiffness: the slope of
    its law off the road (the generated dphi/de where it is lifted off), once per member.  Rows of
    ``e`` and ``phi``: every member's ``samples`` samples, member by member.
    """
    loads = np.array(phi)
    contacts = [k for k, j in enumerate(keep) if info.kinds[j] == "contact"]
    if contacts:
        e_static = members.e_static
        off = np.where(np.isin(np.arange(e.shape[-1]), contacts), 1.0 - e_static, 0.0)
        stiffness = np.repeat(forces(off, np.zeros_like(off), e_static, members.design)[1], samples, axis=0)
        e_static = np.repeat(e_static, samples, axis=0)
        for k in contacts:
            loads[:, k] = phi[:, k] - stiffness[:, k] * (e_static[:, k] + e[:, k])
    return loads


def _event_log(result, labels: list, shape: tuple, system: _System, t, X0) -> tuple:
    """({surface: (member indices, times, directions)}, {surface: engaged at the start}) in the run's shape."""
    events, start = {}, {}
    if not labels:
        return events, start
    g0 = system.events(np.full(X0.shape[0], t[0]), X0, np.arange(X0.shape[0]))
    for k, label in enumerate(labels):
        pick = result.event_index == k
        flat = result.event_member[pick]
        members = (np.array(np.unravel_index(flat, shape)).T.reshape(-1, len(shape)) if shape
                   else np.zeros((flat.size, 0), dtype=int))
        events[label] = (members, result.event_time[pick], result.event_direction[pick])
        start[label] = (g0[:, k] > 0).reshape(shape)
    return events, start
