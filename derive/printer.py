"""Printer of SymPy expressions as vectorised numpy code.

A subclass of SymPy's :class:`~sympy.printing.numpy.NumPyPrinter` that writes
integer powers as integers (``1/ms**2``, not ``ms**(-2.0)``), rationals as
exact integer quotients (``(1/3)``) and square roots as ``_numpy.sqrt``, so
the generated code is exact where it can be and reads like the paper.

Piecewise functions (the nonlinear elements' laws) print as nested
``_numpy.where(condition, value, otherwise)`` and ``Max``/``Min`` as nested
``_numpy.maximum``/``_numpy.minimum``: elementwise, broadcasting like the
rest of the code (numpy's ``select`` and ``amax`` over a tuple, SymPy's
defaults, need equal shapes and a ``default=`` keyword).  A Piecewise must
end in a ``True`` branch (defined everywhere: no NaN default).

The generated modules import numpy as ``_numpy`` (a private name: a layout
parameter named ``numpy`` cannot shadow it), so every module reference the
printer writes is rewritten from ``numpy.`` to :data:`MODULE`.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE

__all__ = ["MODULE", "BatchPrinter", "print_code"]

# The name the generated modules bind numpy to (``import numpy as _numpy``).
MODULE = "_numpy"


class BatchPrinter(NumPyPrinter):
    """NumPy printer for elementwise expressions over a batch of parameters."""

    def __init__(self, settings: dict | None = None) -> None:
        base = {"fully_qualified_modules": True, "inline": True, "allow_unknown_functions": False}
        base.update(settings or {})
        super().__init__(base)

    def _module_format(self, fqn: str, register: bool = True) -> str:
        name = super()._module_format(fqn, register)
        if name == "numpy" or name.startswith("numpy."):
            return MODULE + name[len("numpy"):]
        return name

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exp = expr.base, expr.exp
        prec = PRECEDENCE["Pow"]
        if exp.is_Integer:
            b = self.parenthesize(base, prec, strict=True)
            if exp == -1:
                return f"1/{b}"
            if exp < 0:
                return f"1/{b}**{-int(exp)}"
            if exp in (3, 4) and base.is_Symbol:
                # numpy's power has fast paths for 2 and 0.5 only: a cube is ~80x a product of three
                return "(" + "*".join([b] * int(exp)) + ")"
            return f"{b}**{int(exp)}"
        if exp == sp.S.Half:
            return f"{self._module_format('numpy.sqrt')}({self._print(base)})"
        if exp == -sp.S.Half:
            return f"1/{self._module_format('numpy.sqrt')}({self._print(base)})"
        return super()._print_Pow(expr, rational=rational)

    def _print_Piecewise(self, expr: sp.Piecewise) -> str:
        *branches, (last, otherwise) = expr.args
        if otherwise != sp.true:
            raise ValueError(f"a Piecewise must end in a True branch (defined everywhere), got {expr}")
        text = self._print(last)
        for value, condition in reversed(branches):
            text = f"{self._module_format('numpy.where')}({self._print(condition)}, {self._print(value)}, {text})"
        return text

    def _print_Max(self, expr: sp.Max) -> str:
        return self._nested("numpy.maximum", expr.args)

    def _print_Min(self, expr: sp.Min) -> str:
        return self._nested("numpy.minimum", expr.args)

    def _nested(self, function: str, args: tuple) -> str:
        text = self._print(args[-1])
        for a in reversed(args[:-1]):
            text = f"{self._module_format(function)}({self._print(a)}, {text})"
        return text

    def _print_Rational(self, expr: sp.Rational) -> str:
        return f"({int(expr.p)}/{int(expr.q)})"

    def _print_Integer(self, expr: sp.Integer) -> str:
        return str(int(expr))


def print_code(expr: sp.Expr) -> str:
    """Print ``expr`` as numpy code (numpy referred to as :data:`MODULE`)."""
    return BatchPrinter().doprint(expr)
