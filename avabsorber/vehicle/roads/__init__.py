"""roads."""

__all__: list = []
