"""loop."""

__all__: list = []
