"""measures."""

__all__: list = []
