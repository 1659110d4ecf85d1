"""The symbolic side of avabsorber: layouts, derivation, verification, codegen.

Importing this package is cheap; SymPy is imported by the submodules that need
it (:mod:`.equations`, :mod:`.codegen`, :mod:`.lagrange`, :mod:`.paper`).
"""

__all__ = ["layout"]
