"""General batched numerics: they know nothing about vehicles.

Stacks of small matrices of shape ``(*S, n, n)`` advance together:

- :mod:`.care` and :mod:`.lqr` (gathered in :mod:`.riccati`): continuous
  algebraic Riccati equations and LQR (``solve_care``, ``lqr``);
- :mod:`.lyapunov`: Lyapunov equations and steady-state covariances;
- :mod:`.discretize`: zero- and first-order-hold discretisation, the steady covariance;
- :mod:`.kalman`: Kalman filters (the dual Riccati equation, batched), detectability;
- :mod:`.intensity`: the one rule for a noise intensity W (a scalar per
  member, or ``intensity_matrix(M)``; an ambiguous square is refused);
- :mod:`.ode`: batched adaptive Dormand-Prince integration with a step per member, output on a
  common grid, events located on the dense output (``integrate``, ``OdeResult``);
- :mod:`.outcome`: per-member outcomes (``errors="raise"`` or ``"nan"``).

Depends on numpy and scipy only; the vehicle layer (:mod:`avabsorber.vehicle`)
builds on it, never the other way round.
"""

from .discretize import discrete_covariance, discretize, foh_discretize
from .intensity import IntensityMatrix, intensity_matrix
from .kalman import KalmanResult, NotDetectableError, lqe, undetectable_modes
from .lyapunov import NotStableError, lyapunov_residual, solve_discrete_lyapunov, solve_lyapunov, state_covariance
from .ode import OdeResult, integrate
from .outcome import BatchMemberWarning, BatchOutcome
from .riccati import (LQRResult, NotStabilisableError, RiccatiError, care_error_estimate, care_residual, lqr,
                      solve_care)

__all__ = [
    "IntensityMatrix", "intensity_matrix", "KalmanResult", "NotDetectableError", "foh_discretize", "lqe", "undetectable_modes",
    "OdeResult", "integrate", "BatchMemberWarning", "BatchOutcome", "LQRResult", "NotStabilisableError", "NotStableError", "RiccatiError",
    "care_error_estimate", "care_residual", "discrete_covariance", "discretize", "lqr", "lyapunov_residual",
    "solve_care", "solve_discrete_lyapunov", "solve_lyapunov", "state_covariance",
]
