"""Shared test data: the paper's case and random physically valid designs.

Paper case: Reina and Delle Rose (2016), Table 1 (ms, mn, k, copt, kp), eq. (17)
(Den Hartog tuning), md = ms/20, weights of Section 4.1.
"""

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
