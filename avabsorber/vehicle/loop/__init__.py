"""The closed loop, the one type every design returns and every measure reads, with its own covariance measures.

It reads the models and the roads only; the measures and the designs read it.
"""

__all__: list = []
