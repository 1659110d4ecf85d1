"""What is measured on a closed loop: frequency responses, ISO 2631 comfort, limits, simulations, export.

The measures read the loop; the loop cannot import them.  Loading this room
attaches the loop's methods that alias the measures (:mod:`.loop_methods`).
"""

from . import loop_methods  # noqa: F401  (attaches ClosedLoop's measure methods)

__all__: list = []
