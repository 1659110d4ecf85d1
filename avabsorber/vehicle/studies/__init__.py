"""Many designs at once: sweeps over parameter grids, exact gradients and gradient-based optimisation.
"""

__all__: list = []
