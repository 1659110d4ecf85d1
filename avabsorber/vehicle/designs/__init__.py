"""designs."""

__all__: list = []
