"""Shared test data: the paper's case, random physically valid designs, every shipped model's values.

Paper case: Reina and Delle Rose (2016), Table 1 (ms, mn, k, copt, kp), eq. (17)
(Den Hartog tuning), md = ms/20, weights of Section 4.1.
"""

from functools import lru_cache

import numpy as np

import avabsorber as av

# Reina and Delle Rose (2016), Table 1.
TABLE_1 = dict(ms=454.5, mn=45.45, k=27625.0, copt=2801.0, kp=221000.0)
# Section 4.1: weights of the passive and the active absorber.
WEIGHTS_PASSIVE = dict(rho1=5.0e4, rho2=5.0e3, rho3=0.0)
WEIGHTS_ACTIVE = dict(rho1=5.0e4, rho2=5.0e3, rho3=1.0e-5)


def paper_absorber(c=None):
    ms, k = TABLE_1["ms"], TABLE_1["k"]
    md = ms / 20
    kd, cd = av.den_hartog(ms, md, k)
    c = TABLE_1["copt"] if c is None else c
    return dict(ms=ms, mn=TABLE_1["mn"], md=md, k=k, c=c, kp=TABLE_1["kp"], kd=kd, cd=cd)


def random_absorbers(size, seed):
    """Designs around the paper's: xi in [0.05, 1.5], stiffnesses and masses +-30 %."""
    rng = np.random.default_rng(seed)
    base = paper_absorber()
    out = {k: v * rng.uniform(0.7, 1.3, size) for k, v in base.items() if k not in ("c",)}
    xi = rng.uniform(0.05, 1.5, size)
    out["c"] = av.damping_from_ratio(xi, out["ms"], out["k"])
    out["cd"] = out["cd"] * rng.uniform(0.3, 3.0, size)
    return out


def random_active_suspensions(size, seed):
    rng = np.random.default_rng(seed)
    out = {k: TABLE_1[k] * rng.uniform(0.7, 1.3, size) for k in ("ms", "mn", "k", "kp")}
    out["c"] = av.damping_from_ratio(rng.uniform(0.05, 1.5, size), out["ms"], out["k"])
    return out


def plant(model, params, weights):
    m = av.load_model(model)
    A, B1, B2 = m.state_space(**params)
    Q, N, R = m.cost(**params, **weights)
    return tuple(np.ascontiguousarray(x) for x in (A, B1, B2, Q, N, R))


# --- every shipped model: sensible and random parameters, weights, designs; a model of two roads


def base_values(name):
    """Physically sensible parameters of a shipped model, by name (the paper's car and Den Hartog tunings)."""
    ms, mn, k, kp = 454.5, 45.45, 27625.0, 221000.0
    md = ms / 20
    kd, cd = (float(v) for v in av.den_hartog(ms, md, k))
    kw, cw = (float(v) for v in av.den_hartog(mn, md, k + kp))
    mh = 20.0
    ks = mh * (2 * np.pi * 4.0) ** 2
    pool = dict(ms=ms, mn=mn, md=md, k=k, c=2801.0, kp=kp, kd=kd, cd=cd, mw=md, kw=kw, cw=cw, mh=mh, ks=ks,
                cs=2 * 0.3 * np.sqrt(ks * mh), b=50.0)
    if name == "seat_absorber":
        pool["ms"] = ms - mh
    model = av.load_model(name)
    if "Iy" in model.parameters:  # the half and full cars: the parameter set the derivation records
        from avabsorber.vehicle import cars as data

        pool = dict(data.FULL_CAR if "Ix" in model.parameters else data.HALF_CAR, **data.ABSORBERS)
    return {p: pool[p] for p in model.parameters}


def random_values(name, size, seed):
    """Parameters x U(0.6, 1.5), dampings x U(0.2, 3) more: light to heavy damping."""
    rng = np.random.default_rng(seed)
    values = {k: v * rng.uniform(0.6, 1.5, size) for k, v in base_values(name).items()}
    for damping in ("c", "cd", "cw", "cs"):
        if damping in values:
            values[damping] = values[damping] * rng.uniform(0.2, 3.0, size)
    return values


def weights(name, active):
    w = dict(rho0=1.0, rho1=5e4, rho2=5e3, rho3=1e-5 if active else 0.0)
    return {k: w[k] for k in av.load_model(name).weights}


KINDS = [(name, active) for name in av.catalogue() for active in (False, True)
         if not active or av.load_model(name).m > 0]


CATALOGUE_SEED = 77


@lru_cache(maxsize=None)
def catalogue_designs(name, active, size=4):
    """``size`` random designs of a shipped model (passive, or LQR if ``active``), shared by the tests."""
    design = av.lqr_design if active else av.passive_design
    return design(name, **random_values(name, size, CATALOGUE_SEED), **weights(name, active))


def scipy_covariance(A, B, W):
    """The state covariance X of x' = A x + B w, w of intensity W: SciPy's Lyapunov solver."""
    import scipy.linalg as sl

    return sl.solve_continuous_lyapunov(A, -B @ W @ B.T)


@lru_cache(maxsize=None)
def failed_lqr_pair():
    """Two LQR designs whose member 1 failed (NaN, with its reason), as a failing solve leaves them.

    Made to fail here rather than by a hard problem: what the solver can solve
    changes as it improves (rho3 = 0 used to fail and now solves), while what is
    tested is that a failed member is refused downstream, by name.
    """
    import dataclasses

    from avabsorber.numerics.outcome import BatchOutcome

    cl = av.lqr_design("absorber", **paper_absorber(), rho1=5e4, rho2=5e3, rho3=np.array([1e-5, 2e-5]))
    bad = np.array([False, True])
    nan = lambda M: np.where(bad.reshape((2,) + (1,) * (M.ndim - 1)), np.nan, M)  # noqa: E731
    return dataclasses.replace(cl, A=nan(cl.A), C=nan(cl.C), G=nan(cl.G), errors="nan",
                               outcome=BatchOutcome(bad, {(1,): "the Riccati equation could not be solved"}))


def two_road_model():
    """Two masses, each on a spring and damper over its own road input (q = 2 disturbances), an actuator between."""
    import types

    mod = types.ModuleType("two_road_model")
    mod.__dict__.update(
        NAME="two_road", PARAMETERS=("m", "k", "c"), PARAMETER_UNITS=("kg", "N/m", "N*s/m"), WEIGHTS=("rho",),
        STATES=("x1", "v1", "x2", "v2"), STATE_DEFINITIONS=("z1 - h1", "z1'", "z2 - h2", "z2'"),
        STATE_UNITS=("m", "m/s", "m", "m/s"), CONTROLS=("u",), DISTURBANCES=("d1", "d2"),
        OUTPUTS=("stroke1", "stroke2", "actuator_force"), OUTPUT_UNITS=("m", "m", "N"),
        COST=(("stroke1", 1.0), ("stroke2", 1.0), ("actuator_force", "rho")), INPUTS_SHA256="0" * 64)

    def state_space(m, k, c):
        m, k, c = np.broadcast_arrays(*(np.asarray(v, float) for v in (m, k, c)))
        A, B1, B2 = np.zeros(m.shape + (4, 4)), np.zeros(m.shape + (4, 2)), np.zeros(m.shape + (4, 1))
        for i in (0, 2):
            A[..., i, i + 1], A[..., i + 1, i], A[..., i + 1, i + 1] = 1.0, -k / m, -c / m
            B1[..., i, i // 2], B1[..., i + 1, i // 2] = -1.0, c / m
        A[..., 1, 2] = A[..., 3, 0] = 0.1 * k / m  # a weak coupling
        B2[..., 1, 0], B2[..., 3, 0] = 1 / m, -1 / m
        return A, B1, B2

    def outputs(m, k, c):
        shape = np.broadcast_shapes(*(np.shape(v) for v in (m, k, c)))
        C, D = np.zeros(shape + (3, 4)), np.zeros(shape + (3, 1))
        C[..., 0, 0] = C[..., 1, 2] = D[..., 2, 0] = 1.0
        return C, D

    def cost(m, k, c, rho):
        shape = np.broadcast_shapes(*(np.shape(v) for v in (m, k, c, rho)))
        Q = np.zeros(shape + (4, 4))
        Q[..., 0, 0] = Q[..., 2, 2] = 1.0
        return Q, np.zeros(shape + (4, 1)), np.broadcast_to(np.asarray(rho, float), shape)[..., None, None]

    mod.state_space, mod.outputs, mod.cost = state_space, outputs, cost
    return av.load_model(mod)


# --- designs built on first use (cached), shared by the bad-input tables


@lru_cache(maxsize=None)
def paper_passive():
    """The paper's passive absorber design."""
    return av.passive_design("absorber", **paper_absorber(), **WEIGHTS_PASSIVE)


@lru_cache(maxsize=None)
def paper_lqr():
    """The paper's active (LQR) absorber design."""
    return av.lqr_design("absorber", **paper_absorber(), **WEIGHTS_ACTIVE)


@lru_cache(maxsize=None)
def paper_passive_pair():
    """Two passive absorber designs, damping ratios 0.2 and 0.6."""
    c = av.damping_from_ratio(np.array([0.2, 0.6]), 454.5, 27625.0)
    return av.passive_design("absorber", **paper_absorber(c), **WEIGHTS_PASSIVE)


@lru_cache(maxsize=None)
def car_design(name="half_car"):
    """A passive design of a shipped car (half_car by default) at its recorded parameters."""
    return av.passive_design(name, **base_values(name), **weights(name, False))


@lru_cache(maxsize=None)
def failed_lqg_design():
    """Two LQG designs of the absorber, member 0 undamped (c = 0, cd = 0, kd tuned to the wheel): it fails."""
    import warnings

    from avabsorber.vehicle import lqg

    v = dict(paper_absorber(), **WEIGHTS_ACTIVE, cd=0.0)
    v["kd"] = v["md"] * (v["kp"] + v["k"]) / v["mn"]
    v["c"] = np.array([0.0, 2801.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return lqg.lqg_design("absorber", {"sprung_acceleration": 1e-4}, 1e-3, errors="nan", **v)

