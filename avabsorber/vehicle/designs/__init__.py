"""The designs of a model: ``design(model, control)`` and the controllers it chooses from.

They read the loop (which they return) and the measures (the ISO weighting filters of the shaped LQR, the
frequency grid of the Pade error).
"""

__all__: list = []
