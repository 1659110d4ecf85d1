"""The paper typed from its text and solved with SciPy directly: the tests' second route to every claim.

Eq. (7) with Table 1 (``helpers.TABLE_1``), md = ms/20 (or, read otherwise,
(ms + mn)/20) and Den Hartog's eq. (17) (or its readings: the radical as
sqrt(3)/2, Warburton's white-noise optimum); the cost of eq. (12) written as
(zs'')^2 + rho1 x1^2 + rho2 x3^2 + rho3 u^2 with zs'' = A[1] x + B2[1] u; the
standard active suspension (Butsuen) with its actuator in parallel with k and
c.  solve_continuous_are, solve_continuous_lyapunov and minimize_scalar; no
value is copied from the paper or from an earlier run.
"""

import numpy as np
import scipy.linalg as sl
from scipy.optimize import minimize_scalar

from helpers import TABLE_1

XI = np.linspace(0.05, 1.5, 291)  # Figure 2's abscissa
ROWS = {"sprung_acceleration": 0, "suspension_stroke": 1, "tyre_deflection": 2}


def car(xi=None, tuning="eq17", absorber_mass="sprung", c=None):
    """Table 1 and the absorber of a reading; the suspension damping from xi (c = 2 xi sqrt(ms k)), c or copt."""
    ms, mn, k, kp = (TABLE_1[key] for key in ("ms", "mn", "k", "kp"))
    md = (ms if absorber_mass == "sprung" else ms + mn) / 20
    kd = k * ms * md / (ms + md) ** 2
    if tuning == "eq17":
        cd = md / (ms + md) * np.sqrt(1.5 * kd * ms ** 2 / (ms + md))
    elif tuning == "sqrt3_over_2":
        cd = md / (ms + md) * np.sqrt(3) / 2 * np.sqrt(kd * ms ** 2 / (ms + md))
    else:  # Warburton: f = sqrt(1 + mu/2) / (1 + mu), zeta^2 = mu (1 + 3 mu/4) / (4 (1 + mu) (1 + mu/2))
        mu = md / ms
        wd = np.sqrt(1 + mu / 2) / (1 + mu) * np.sqrt(k / ms)
        kd = md * wd ** 2
        cd = 2 * md * wd * np.sqrt(mu * (1 + 3 * mu / 4) / (4 * (1 + mu) * (1 + mu / 2)))
    copt = np.sqrt(k * ms / 2) * np.sqrt((kp + 2 * k) / kp)
    if c is None:
        c = copt if xi is None else 2 * xi * np.sqrt(ms * k)
    return dict(ms=ms, mn=mn, md=md, k=k, kp=kp, kd=kd, cd=cd, c=c)


def absorber_plant(p):
    """Eq. (7): states x1 = zs - zn, x2 = zs', x3 = zn - h, x4 = zn', x5 = zd - zs, x6 = zd'."""
    ms, mn, md, k, c, kp, kd, cd = (p[key] for key in ("ms", "mn", "md", "k", "c", "kp", "kd", "cd"))
    A = np.array([[0, 1, 0, -1, 0, 0],
                  [-k / ms, -(c + cd) / ms, 0, c / ms, kd / ms, cd / ms],
                  [0, 0, 0, 1, 0, 0],
                  [k / mn, c / mn, -kp / mn, -c / mn, 0, 0],
                  [0, -1, 0, 0, 0, 1],
                  [0, cd / md, 0, 0, -kd / md, -cd / md]])
    B1 = np.array([[0.0], [0], [-1], [0], [0], [0]])
    B2 = np.array([[0.0], [-1 / ms], [0], [0], [0], [1 / md]])
    # outputs: sprung acceleration (without u), stroke x1, tyre x3, absorber stroke x5, actuator velocity x6 - x2
    C = np.vstack([A[1], np.eye(6)[0], np.eye(6)[2], np.eye(6)[4], np.eye(6)[5] - np.eye(6)[1]])
    return A, B1, B2, C


def conventional_plant(p):
    """The quarter car of eq. (7) without the absorber (x1-x4)."""
    ms, mn, k, c, kp = (p[key] for key in ("ms", "mn", "k", "c", "kp"))
    A = np.array([[0, 1, 0, -1], [-k / ms, -c / ms, 0, c / ms], [0, 0, 0, 1], [k / mn, c / mn, -kp / mn, -c / mn]])
    B1 = np.array([[0.0], [0], [-1], [0]])
    B2 = np.array([[0.0], [1 / ms], [0], [-1 / mn]])  # actuator in parallel with k and c
    C = np.vstack([A[1], np.eye(4)[0], np.eye(4)[2]])
    return A, B1, B2, C


def design(plant, p, weights, active, G=None):
    """Closed loop (A, B1, C with the force as last row, u = -G x), J per unit W and the r.m.s. by SciPy directly.

    ``G`` fixes the gain (a skyhook law); otherwise the LQR of eq. (12) when ``active``.
    Returns (A_cl, B1, C_cl, J, rms, J without the control term).
    """
    A, B1, B2, C = plant(p)
    n = A.shape[0]
    D = np.zeros((C.shape[0], 1))
    D[0, 0] = B2[1, 0]  # zs'' = A[1] x + B2[1] u
    a, b = A[1][:, None], B2[1, 0]
    Q = a @ a.T
    Q[0, 0] += weights["rho1"]
    Q[2, 2] += weights["rho2"]
    rho3 = weights.get("rho3", 0.0)
    if G is None:
        G = np.zeros((1, n))
        if active:
            N, R = a * b, np.array([[b * b + rho3]])
            P = sl.solve_continuous_are(A, B2, Q, R, s=N)
            G = np.linalg.solve(R, (P @ B2 + N).T)
    Acl, Ccl = A - B2 @ G, np.vstack([C - D @ G, -G])
    X = sl.solve_continuous_lyapunov(Acl, -B1 @ B1.T)
    N = a * b
    Qcl = Q - N @ G - G.T @ N.T + b * b * G.T @ G  # the integrand of eq. (12) under u = -G x, rho3 apart
    performance = float(np.trace(Qcl @ X))
    control = rho3 * float((G @ X @ G.T)[0, 0])
    return Acl, B1, Ccl, performance + control, np.sqrt(np.diag(Ccl @ X @ Ccl.T)), performance


def absorber(xi, weights, active, **reading):
    return design(absorber_plant, car(xi, **reading), weights, active)


def conventional(weights, active=False, c=None):
    return design(conventional_plant, car(c=c), weights, active)


def gains(closed_loop, omega):
    """|C (j w I - A)^-1 B1| for every w: (F, outputs)."""
    A, B1, C = closed_loop[:3]
    M = 1j * omega[:, None, None] * np.eye(A.shape[0]) - A
    return np.abs(C @ np.linalg.solve(M, np.broadcast_to(B1, (omega.size,) + B1.shape)))[..., 0]


def least(J, lo=0.05, hi=1.5, points=59):
    """The minimiser of J(x) on [lo, hi]: a grid, then a bounded scalar search between the best point's neighbours."""
    grid = np.linspace(lo, hi, points)
    values = []
    for x in grid:
        try:
            values.append(J(x))
        except (np.linalg.LinAlgError, ValueError):  # no stabilising LQR there
            values.append(np.inf)
    i = int(np.argmin(values))
    return minimize_scalar(J, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, points - 1)]), method="bounded",
                           options={"xatol": 1e-7}).x


def xi_opt(weights, active, **reading):
    return least(lambda x: absorber(x, weights, active, **reading)[3])
