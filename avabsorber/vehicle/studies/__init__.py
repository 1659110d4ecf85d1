"""Many designs at once: sweeps over parameter grids, exact gradients and gradient-based optimisation.

- :mod:`.sweep`: J and r.m.s. over broadcast grids (and speeds, exact in the delay);
- :mod:`.loop_derivatives`: the derivative of every design's closed loop (gains' Riccati sensitivities);
- :mod:`.delayed_derivative`: the derivative of the exact delayed covariance;
- :mod:`.gradient`: the exact gradients of J, variances and a_w (the public functions);
- :mod:`.optimisation`: H2-optimal design from many starts (the numerics' projected BFGS), under constraints;
- :mod:`.budget`: the LQR weights that meet a k-sigma travel (or force) budget, and what it costs.
"""

__all__: list = []
