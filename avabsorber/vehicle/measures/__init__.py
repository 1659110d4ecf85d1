"""measures."""

from . import loop_methods  # attaches the closed loop's measure methods (see the module)

__all__: list = []
