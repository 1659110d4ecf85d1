"""The generated models: loading them, their contract and runtime helpers, the cars' data, a model's plant.
"""

__all__: list = []
