"""Riccati equations and LQR: the public names, gathered from their modules.

:mod:`.care` solves the batched CARE (eq. 15) and measures it
(:func:`care_residual`, :func:`care_error_estimate`); :mod:`.lqr` designs
the gain (eq. 16).  The parts: ``_balance`` (units-free scaling),
``_sda`` (doubling), ``_refine`` (Newton and SciPy),
``_stabilisability`` (diagnosis of failures).
"""

from .care import NotStabilisableError, RiccatiError, care_error_estimate, care_residual, solve_care
from .lqr import LQRResult, lqr

__all__ = ["RiccatiError", "NotStabilisableError", "LQRResult", "solve_care", "lqr", "care_residual",
           "care_error_estimate"]
