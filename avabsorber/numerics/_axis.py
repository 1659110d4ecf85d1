"""Is a Hamiltonian eigenvalue within rounding of the imaginary axis?  And is a closed loop slow enough to ask?

A stabilising solution of eq. (15) exists when the Hamiltonian (cross term
removed: Ah = A - B R^-1 N^T, G = B R^-1 B^T, H = Q - N R^-1 N^T)

    Ham = [[Ah, -G], [-H, -Ah^T]]

has no eigenvalue on the imaginary axis.  In floating point the question is
whether an eigenvalue is on the axis *to working precision*: whether
perturbing the data A, B, Q, R, N by rounding errors (a relative eps in every
entry) can move it there.  To first order an eigenvalue lambda with right and
left eigenvectors x, y moves by at most

    delta = eps |y|^T E |x| / |y^H x|,

E = [[|A| + |B| |R^-1| |N|^T, |B| |R^-1| |B|^T], [|Q| + |N| |R^-1| |N|^T, (.)^T]]
bounding, entry by entry, the change of Ham (before the cancellations in Ah
and H: a state that the cost sees only through the rounding of
Q - N R^-1 N^T has a weight of order eps |Q|, not its computed value).  An
eigenvalue with |Re lambda| <= ``_ROUNDING`` delta is within rounding of the
axis.  This is a componentwise condition number: it does not change when
states, inputs, cost or time are rescaled (diagonal scalings, x -> T x,
u -> S u, J -> c J, t -> tau t), so neither does the verdict.

The paper's absorber LQR without an absorber-stroke weight (rho3 = 0) is
the case in point: the cost sees the absorber stroke only through rounding
(an undetectable mode at s = 0 of the exact problem), and the computed
problem has, from one float of kd to the next, a closed-loop mode at
-1e-4..-1e-7, none, or one on the axis.  There |Re lambda| / delta is at
most 2.4 over 1600 random designs; CAREX 14 (a genuine closed-loop mode
5e-13 from the axis) has 450.

The test costs an eigendecomposition of the 2n x 2n Hamiltonian, so it runs
only on members whose closed loop is slow in the sense of the Cayley
certificate (:func:`_slow`), which every path of the solver recognises:
the Schur path from the eigenvalues it has, the batched path from the
powers of its certificate (:func:`._refine._hurwitz`), whatever its
coordinates.
"""

from __future__ import annotations

import numpy as np

from ._checks import _transpose
from ._iterate import _inv, _inv_checked

__all__: list = []

_EPS = np.finfo(float).eps
# An eigenvalue within this many first-order rounding shifts of the imaginary axis is "on" it (see above).
_ROUNDING = 16.0
# A closed loop is slow when the Cayley certificate with the geometric-mean shift cannot prove it Hurwitz in
# fewer than _SLOW squarings (rho(C)^(2^_SLOW) > 1/2); :func:`._refine._hurwitz` proves the others "quick"
# from the same powers.  Over wide weight ranges the ordinary absorbers need at most 4.9 squarings by their
# spectrum (the active suspension 6.1), the rho3 = 0 absorbers at least 5.1 (6.3 with rho1 >= 2, 9.4 with the
# paper's weights): the threshold decides only which members pay for the test.
_SLOW = 5.0


def _slow(lam: np.ndarray) -> np.ndarray:
    """True where the stable spectrum ``lam`` (shape (b, n)) needs at least ``_SLOW`` Cayley squarings.

    With g the geometric mean of |lambda| (the shift of :func:`._refine._hurwitz`
    and of the Schur path), mu = (lambda + g) / (lambda - g) and
    1 - |mu|^2 = 4 g |Re lambda| / |lambda - g|^2.  The certificate
    ||C^(2^j)||_F <= 1/2 is impossible while rho(C)^(2^j) > 1/2 (the norm of a
    power is at least the power of the spectral radius, in any coordinates),
    so a member with rho(C)^(2^_SLOW) >= 1/2, i.e. 2^_SLOW (-ln rho(C)) <= ln 2,
    is slow on every path.  A slow mode near s = 0 (|lambda| << g) or a lightly
    damped one (1 - |mu|^2 <= 4 |Re lambda| / |lambda| for any g) makes a
    closed loop slow; its ratios to the other modes do not depend on the units.
    """
    with np.errstate(all="ignore"):
        g = np.exp(np.log(np.abs(lam)).mean(axis=-1, keepdims=True))
        q = -4 * g * lam.real / ((g - lam.real) ** 2 + lam.imag ** 2)
        contraction = (-0.5 * np.log1p(-np.minimum(q, 1.0))).min(axis=-1)
        # NaN (a zero eigenvalue, g = 0) counts as slow
        return ~(contraction * 2.0 ** _SLOW > np.log(2))


def _within_rounding(A, B, Q, R, N) -> np.ndarray:
    """True where the Hamiltonian of eq. (15) has an eigenvalue within rounding of the imaginary axis (flat stacks).

    See the module docstring: |Re lambda| <= ``_ROUNDING`` eps |y|^T E |x| / |y^H x|
    for some eigenvalue.  Members whose eigenvectors do not invert (a
    defective spectrum to working precision) count as within rounding;
    members with non-finite data or an R that does not invert as well
    (nothing is known about them).
    """
    b = A.shape[0]
    out = np.ones(b, dtype=bool)
    with np.errstate(all="ignore"):
        Ri, inverted = _inv(R)
        Ham, E = _hamiltonian_and_bound(A, B, Q, Ri, N)
        live = np.flatnonzero(inverted & np.isfinite(Ham).all(axis=(-1, -2)) & np.isfinite(E).all(axis=(-1, -2)))
        if live.size == 0:
            return out
        lam, X = np.linalg.eig(Ham[live])
        Y, ok = _inv_checked(X)  # rows: left eigenvectors with y^H x = 1
        Y[~ok] = 0.0
        delta = _EPS * np.einsum("bji,bik,bkj->bj", np.abs(Y), E[live], np.abs(X))
        near = (np.abs(lam.real) <= _ROUNDING * delta).any(axis=-1)
        out[live] = near | ~ok
    return out


def _hamiltonian_and_bound(A, B, Q, Ri, N) -> tuple:
    """(Ham, E) from R^-1: the Hamiltonian and the entrywise bound of its change under relative perturbations."""
    b, n = A.shape[0], A.shape[-1]
    aB, aN, aRi = np.abs(B), np.abs(N), np.abs(Ri)
    Ham = np.empty((b, 2 * n, 2 * n))
    E = np.empty((b, 2 * n, 2 * n))
    RiNT, RiBT = Ri @ _transpose(N), Ri @ _transpose(B)
    G, H = B @ RiBT, Q - N @ RiNT
    Ham[:, :n, :n] = A - B @ RiNT
    Ham[:, :n, n:] = -(G + _transpose(G)) / 2
    Ham[:, n:, :n] = -(H + _transpose(H)) / 2
    Ham[:, n:, n:] = -_transpose(Ham[:, :n, :n])
    aBRi = aB @ aRi
    E[:, :n, :n] = np.abs(A) + aBRi @ _transpose(aN)
    E[:, :n, n:] = aBRi @ _transpose(aB)
    E[:, n:, :n] = np.abs(Q) + aN @ aRi @ _transpose(aN)
    E[:, n:, n:] = _transpose(E[:, :n, :n])
    return Ham, E
