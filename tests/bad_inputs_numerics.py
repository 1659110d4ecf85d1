"""Bad inputs of the batched numerics (solve_care, lqr, Lyapunov, discretisation): named errors."""

import numpy as np
import pytest

import avabsorber as av
from avabsorber import numerics
from helpers import paper_absorber

A2 = np.array([[0.0, 1.0], [-1.0, -0.5]])
B2 = np.array([[0.0], [1.0]])
I2, I1 = np.eye(2), np.eye(1)


def care(**change):
    args = dict(A=A2, B=B2, Q=I2, R=I1)
    args.update(change)
    return lambda: numerics.solve_care(**args)


CASES = [
    pytest.param(care(A=np.ones((2, 3))), ValueError, r"A must have shape \(\.\.\., n, n\); got \(2, 3\)", id="care-A-not-square"),
    pytest.param(care(A=np.ones(2)), ValueError, r"A must have at least 2 dimensions", id="care-A-1d"),
    pytest.param(care(B=np.ones((3, 1))), ValueError, r"B must have shape \(\.\.\., 2, m\) to match the 2 states", id="care-B-rows"),
    pytest.param(care(B=np.zeros((2, 0)), R=np.zeros((0, 0))), ValueError, r"B has no columns", id="care-B-empty"),
    pytest.param(care(Q=np.eye(3)), ValueError, r"Q must have shape \(\.\.\., 2, 2\)", id="care-Q-shape"),
    pytest.param(care(R=np.eye(2)), ValueError, r"R must have shape \(\.\.\., 1, 1\)", id="care-R-shape"),
    pytest.param(care(N=np.zeros((2, 2))), ValueError, r"N must have shape \(\.\.\., 2, 1\)", id="care-N-shape"),
    pytest.param(care(A=A2 * 1j), TypeError, r"A must be a real array; got complex data", id="care-A-complex"),
    pytest.param(care(B=None), TypeError, r"B must be a real array; got None", id="care-B-none"),
    pytest.param(care(Q=np.eye(2, dtype=bool)), TypeError, r"Q must be a real array; got boolean data", id="care-Q-bool"),
    pytest.param(care(R=np.array([[object()]])), TypeError, r"R must be a real array; got object data", id="care-R-object"),
    pytest.param(care(A="not a matrix"), TypeError, r"A must be a real array; got string data", id="care-A-string"),
    pytest.param(care(A=[[1.0, 2.0], [3.0]]), TypeError, r"A must be a real array; got list that is not a rectangular", id="care-A-ragged"),
    pytest.param(care(A=np.array([[np.nan, 1], [-1, -0.5]])), ValueError, r"A must be finite; it has NaN or inf", id="care-A-nan"),
    pytest.param(care(Q=np.stack([I2, np.full((2, 2), np.inf)])), ValueError, r"Q must be finite; it has NaN or inf at batch index 1", id="care-Q-inf-member"),
    pytest.param(care(R=np.array([[0.0]])), ValueError, r"R must be symmetric positive definite", id="care-R-zero"),
    pytest.param(care(R=np.stack([I1, -I1, I1])), ValueError, r"R must be symmetric positive definite; it is not at batch index 1", id="care-R-negative-member"),
    pytest.param(care(Q=np.array([[1.0, 2.0], [0.0, 1.0]])), ValueError, r"Q must be symmetric", id="care-Q-asymmetric"),
    pytest.param(care(A=np.diag([1.0, -1.0])), av.NotStabilisableError, r"\(A, B\) must be stabilisable", id="care-not-stabilisable"),
    pytest.param(care(Q=np.zeros((2, 2)), A=np.array([[0.0, 1], [-1, 0]])), av.RiccatiError, r"imaginary axis", id="care-axis-mode"),
    # the cost sees the absorber stroke only through rounding: no stabilising solution to working precision
    pytest.param(lambda: av.lqr_design("absorber", **paper_absorber(), rho1=5e4, rho2=5e3, rho3=0.0), av.RiccatiError,
                 r"imaginary axis, or within rounding of it .* a state the cost sees only through rounding errors",
                 id="lqr-stroke-seen-through-rounding"),
    pytest.param(care(R=np.array([[1e-300]])), av.RiccatiError, r"R is numerically zero relative to the state cost", id="care-R-tiny"),
    pytest.param(care(A=np.stack([A2] * 3), Q=np.stack([I2] * 4)), ValueError, r"batch shapes do not broadcast", id="care-broadcast"),
    pytest.param(care(rtol="x"), TypeError, r"rtol must be a real number; got str 'x'", id="care-rtol-string"),
    pytest.param(care(rtol=float("nan")), ValueError, r"rtol must be finite and positive", id="care-rtol-nan"),
    pytest.param(care(rtol=True), TypeError, r"rtol must be a real number; got bool", id="care-rtol-bool"),
    pytest.param(care(errors="ignore"), ValueError, r'errors must be "raise" or "nan"; got \'ignore\'', id="care-errors"),
    pytest.param(care(return_outcome="yes"), TypeError, r"return_outcome must be True or False", id="care-return-outcome"),
    pytest.param(care(errors="nan", A=np.ones((2, 3))), ValueError, r"A must have shape", id="care-shape-raises-even-with-nan"),
    pytest.param(lambda: numerics.lqr(A2, B2, np.diag([1.0, -1.0]), I1), ValueError,
                 r"Q - N R\^-1 N\^T must be positive semidefinite", id="lqr-negative-cost"),
    pytest.param(lambda: numerics.lqr(A2, B2, I2, I1, np.array([[2.0], [0.0]])), ValueError,
                 r"Q - N R\^-1 N\^T must be positive semidefinite", id="lqr-cross-term"),
    pytest.param(lambda: numerics.lqr(A2, B2, I2, I1, errors=None), ValueError, r"errors must be", id="lqr-errors"),
    pytest.param(lambda: numerics.lqr(A2, B2, I2, I1, rtol=[1e-10]), TypeError, r"rtol must be a real number", id="lqr-rtol-list"),
    pytest.param(lambda: numerics.state_covariance(np.diag([1.0, -1.0]), np.ones((2, 1))), av.NotStableError,
                 r"A must be Hurwitz", id="cov-unstable"),
    pytest.param(lambda: numerics.state_covariance(np.stack([-I2, I2, -I2]), np.ones((2, 1))), av.NotStableError,
                 r"not at batch index 1", id="cov-unstable-member"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((3, 1))), ValueError,
                 r"B must have shape \(\.\.\., 2, q\)", id="cov-B-rows"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((2, 1)), W=-1.0), ValueError,
                 r"W must be positive semidefinite", id="cov-W-negative"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((2, 1)), W=np.nan), ValueError,
                 r"W must be finite", id="cov-W-nan"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((2, 1)), W=None), TypeError,
                 r"W must be a real array; got None", id="cov-W-none"),
    pytest.param(lambda: numerics.state_covariance(-I2 + 0j, np.ones((2, 1))), TypeError,
                 r"A must be a real array; got complex data", id="cov-A-complex"),
    pytest.param(lambda: numerics.state_covariance(np.full((2, 2), np.inf), np.ones((2, 1))), ValueError,
                 r"A must be finite", id="cov-A-inf"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((2, 1)), errors="NaN"), ValueError,
                 r'errors must be "raise" or "nan"', id="cov-errors"),
    pytest.param(lambda: numerics.solve_lyapunov(-I2, np.array([[1.0, 1.0], [0.0, 1.0]])), ValueError,
                 r"Q must be symmetric", id="lyap-Q-asymmetric"),
    pytest.param(lambda: numerics.solve_lyapunov(-I2, np.eye(3)), ValueError, r"Q must have shape \(\.\.\., 2, 2\)", id="lyap-Q-shape"),
    pytest.param(lambda: numerics.solve_lyapunov(-I2, I2, check="no"), TypeError, r"check must be True or False", id="lyap-check"),
    pytest.param(lambda: numerics.solve_lyapunov(I2, I2), av.NotStableError, r"A must be Hurwitz", id="lyap-unstable"),
    pytest.param(lambda: numerics.solve_discrete_lyapunov(1.1 * I2, I2), av.NotStableError, r"Ad must be Schur-stable", id="dlyap-unstable"),
    pytest.param(lambda: numerics.discretize(-I2, np.ones((3, 1)), 0.1), ValueError, r"B must have shape", id="zoh-B-rows"),
    pytest.param(lambda: numerics.discretize(-I2, np.ones((2, 1)), -0.1), ValueError, r"dt must be finite and positive", id="zoh-dt"),
    pytest.param(lambda: numerics.discretize(-I2, np.ones((2, 1)), "0.1"), TypeError, r"dt must be a real number", id="zoh-dt-string"),
    pytest.param(care(A=np.zeros((0, 0)), B=np.zeros((0, 1)), Q=np.zeros((0, 0))), ValueError,
                 r"A must have at least one row and column \(n >= 1\); got shape \(0, 0\)", id="care-n-zero"),
    pytest.param(lambda: numerics.solve_lyapunov(np.zeros((0, 0)), np.zeros((0, 0))), ValueError,
                 r"A must have at least one row and column", id="lyap-n-zero"),
    pytest.param(lambda: numerics.care_residual(A2 + 1j, B2, I2, I1, None, I2), TypeError,
                 r"A must be a real array; got complex data", id="care-residual-complex"),
    pytest.param(lambda: numerics.care_residual(A2, B2, I2, I1, None, np.eye(3)), ValueError,
                 r"P must have shape \(\.\.\., 2, 2\); got \(3, 3\)", id="care-residual-P-shape"),
    pytest.param(lambda: numerics.care_residual(A2, B2, None, I1, None, I2), TypeError,
                 r"Q must be a real array; got None", id="care-residual-Q-none"),
    pytest.param(lambda: numerics.care_error_estimate("x", B2, I2, I1, None, I2), TypeError,
                 r"A must be a real array; got string data", id="care-estimate-string"),
    pytest.param(lambda: numerics.care_error_estimate(A2, B2, I2, I1, np.zeros((2, 2)), I2), ValueError,
                 r"N must have shape \(\.\.\., 2, 1\)", id="care-estimate-N-shape"),
    pytest.param(lambda: numerics.care_error_estimate(A2, np.ones((3, 1)), I2, I1, None, I2), ValueError,
                 r"B must have shape \(\.\.\., 2, m\)", id="care-estimate-B-rows"),
    pytest.param(lambda: numerics.lyapunov_residual(None, I2, I2), TypeError, r"A must be a real array; got None",
                 id="lyap-residual-none"),
    pytest.param(lambda: numerics.lyapunov_residual(-I2, np.eye(3), I2), ValueError, r"X must have shape \(\.\.\., 2, 2\)",
                 id="lyap-residual-X-shape"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2, np.ones((2, 1)), -1.0, 0.1), ValueError,
                 r"W must be nonnegative \(a noise intensity\)", id="dcov-W-negative"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2, np.ones((2, 1)), "x", 0.1), TypeError,
                 r"W must be a real array; got string data", id="dcov-W-string"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2, np.ones((2, 1)), 1.0, 0.0), ValueError,
                 r"dt must be finite and positive; got 0.0", id="dcov-dt-zero"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2, np.ones((2, 1)), 1.0, None), TypeError,
                 r"dt must be a real number; got None$", id="dcov-dt-none"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2, np.ones((3, 1)), 1.0, 0.1), ValueError,
                 r"Gamma must have shape \(\.\.\., 2, q\) to match the 2 states of Phi", id="dcov-Gamma-rows"),
    pytest.param(lambda: numerics.discrete_covariance(0.5 * I2 + 0j, np.ones((2, 1)), 1.0, 0.1), TypeError,
                 r"Phi must be a real array; got complex data", id="dcov-Phi-complex"),
    pytest.param(lambda: numerics.solve_care(A2, B2, I2, I1, workers=0), ValueError,
                 r"workers must be a nonzero integer.*got 0", id="care-workers-zero"),
    pytest.param(lambda: numerics.lqr(A2, B2, I2, I1, workers=2.0), TypeError,
                 r"workers must be an integer or None; got float 2.0", id="lqr-workers-float"),
    pytest.param(lambda: numerics.solve_lyapunov(-I2, I2, workers="all"), TypeError,
                 r"workers must be an integer or None; got str 'all'", id="lyap-workers-str"),
    pytest.param(lambda: numerics.state_covariance(-I2, np.ones((2, 1)), workers=-99), ValueError,
                 r"workers must be a nonzero integer, negative counting back from the \d+ cores", id="cov-workers-low"),
]

CASES += [
    pytest.param(lambda: __import__("avabsorber").foh_discretize(-np.eye(2), np.ones((3, 1)), 0.1), ValueError,
                 r"B must have shape \(\.\.\., 2, q\)", id="numerics-foh-B-rows"),
    pytest.param(lambda: __import__("avabsorber").foh_discretize(np.ones((2, 3)), np.ones((2, 1)), 0.1), ValueError,
                 r"A must have shape", id="numerics-foh-A-square"),
]
