"""studies."""

__all__: list = []
