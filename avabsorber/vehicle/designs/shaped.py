"""Frequency-shaped LQR: an ISO 2631-1 weighting filter in series with an acceleration.

The weighted acceleration replaces the raw one in the cost of eq. (12); the
filter's states are the loop's last states (``_shaped``, reached as
``design(model, "shaped", output=..., weighting=...)``).
"""

from __future__ import annotations

import numpy as np

from ..loop.closed_loop import Controller
from ..measures.iso2631 import _acceleration_row, _default_acceleration, append_weighting, get_weighting
from .state_feedback import _assemble, _lqr

__all__: list = []


def _shaped(p, output, weighting, tracks, errors: str, rtol: float, speed):
    """The frequency-shaped LQR: the cost weighs the ISO 2631-1 weighted acceleration (eq. 12 shaped).

    The plant x' = A x + B1 d + B2 u with the filter driven by the chosen
    acceleration a = c x + d u is the augmented plant

        A_a = [[A, 0], [Bw c, Aw]],  B1_a = [B1; 0],  B2_a = [B2; Bw d],

    and the outputs of the cost are z = [the outputs; a_w], a_w = Cw xw
    (Dw = 0), with the weights w of eq. (12), a_w taking the raw
    acceleration's weight and the raw one 0:

        Q = C_z^T diag(w) C_z,  N = C_z^T diag(w) D_z,  R = D_z^T diag(w) D_z

    (eq. 14 of the augmented state).  u = -G x_a with G = R^-1 (B2_a^T P + N^T)
    and P the stabilising solution of eq. (15) for (A_a, B2_a, Q, R, N).  The
    filter is stable, so (A_a, B2_a) is stabilisable exactly when (A, B2) is.
    The loop's outputs are the model's then the weighted one, with these
    weights; its J is the shaped cost.
    """
    model = p.model
    wt = get_weighting(weighting)
    if output is None:
        output = _default_acceleration(model)
    row = _acceleration_row(model, output, wt)
    if p.w is None:
        raise TypeError(f"design: control='shaped' needs the cost weights of {model.name} "
                        f"({', '.join(model.weights)}) or weights={{output: weight}}")
    A, B1, B2, C, D = p.matrices
    w = p.w
    if not (w[..., row] > 0).all():
        raise ValueError(f"output {output!r} must have a positive weight in the cost of {model.name} "
                         "(its weighted value takes that weight); it has weight 0")
    nw, n_out = wt.order, len(model.outputs)
    shape = np.broadcast_shapes(A.shape[:-2], w.shape[:-1])
    A, B1, B2, C, D = (np.broadcast_to(M, shape + M.shape[-2:]) for M in (A, B1, B2, C, D))
    w = np.broadcast_to(w, shape + (n_out,))
    # The filter in series with the chosen output, driven by the controls (the road enters through
    # the plant only: the outputs have no road feedthrough); rows: the model's, then a_w.
    Aa, B2a, Cz, Dz = append_weighting(A, B2, C, row, wt, D=D)
    B1a = np.concatenate([B1, np.zeros(shape + (nw, B1.shape[-1]))], axis=-2)
    wz = np.concatenate([w, w[..., row:row + 1]], axis=-1).copy()
    wz[..., row] = 0.0  # the weighted acceleration replaces the raw one
    T = lambda M: np.swapaxes(M, -1, -2)
    Q = T(Cz) @ (wz[..., :, None] * Cz)
    N = T(Cz) @ (wz[..., :, None] * Dz)
    R = T(Dz) @ (wz[..., :, None] * Dz)
    design, outcome = _lqr(Aa, B2a, (Q + T(Q)) / 2, N, (R + T(R)) / 2, errors, rtol)
    names = tuple(f"{wt.name}_{i + 1}" for i in range(nw))
    shaped = p.__class__(**{**p.__dict__, "w": wz})
    return _assemble(shaped, design.A_cl, np.ascontiguousarray(B1a), Cz - Dz @ design.G, design.G,
                     Controller("shaped", lqr=design, weighting=wt, output=output), outcome, errors, tracks, speed,
                     state_names=tuple(model.states) + names,
                     output_names=tuple(model.outputs) + (f"{output}_{wt.name}",))
