"""Small-angle kinematics of rigid bodies: the height of a point, derived, never typed.

A body-fixed point at lever arms (x, y) from the centre of mass (x forward,
y to the left, z up) sits, after a pitch theta about the lateral axis and a
roll phi about the longitudinal axis, at ``R_y(theta) R_x(phi) (x, y, 0)``
relative to the centre of mass.  Its height above the rest position is the
vertical component plus the heave z.  :func:`point_height` forms that
expression with SymPy's rotation matrices and linearises it about the rest
position (first-order Taylor term in each coordinate), which gives
``z - x*theta + y*phi``: a positive pitch lowers the front, a positive roll
raises the left side.  Nothing here types that result.
"""

from __future__ import annotations

import functools

import sympy as sp

__all__ = ["point_height", "height_row"]


def _rotation_y(angle: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(angle), 0, sp.sin(angle)], [0, 1, 0], [-sp.sin(angle), 0, sp.cos(angle)]])


def _rotation_x(angle: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0], [0, sp.cos(angle), -sp.sin(angle)], [0, sp.sin(angle), sp.cos(angle)]])


def point_height(coordinates: dict, x: sp.Expr, y: sp.Expr) -> sp.Expr:
    """Linearised height of the point (x, y) of a body with ``coordinates``.

    Parameters
    ----------
    coordinates : dict
        ``{"heave": z, "pitch": theta, "roll": phi}``, any subset, SymPy symbols.
    x, y : sympy.Expr
        Lever arms of the point from the centre of mass.

    Returns
    -------
    sympy.Expr
        The first-order Taylor polynomial of the exact height about the rest
        position, linear in the coordinates.
    """
    theta = coordinates.get("pitch", sp.Integer(0))
    phi = coordinates.get("roll", sp.Integer(0))
    offset = _rotation_y(theta) * _rotation_x(phi) * sp.Matrix([x, y, 0])
    exact = coordinates.get("heave", sp.Integer(0)) + offset[2]
    rest = {c: 0 for c in coordinates.values()}
    linear = exact.subs(rest)
    for c in coordinates.values():
        linear += sp.diff(exact, c).subs(rest) * c
    return sp.expand(linear)


def height_row(coordinates: dict, x: sp.Expr, y: sp.Expr) -> dict:
    """``{dof: coefficient}`` of :func:`point_height`: the point's row of the Jacobian.

    The row is linear in the lever arms, so it is derived once per set of
    degrees of freedom, at symbolic arms, and the arms substituted (a full car
    asks for it at some forty points).
    """
    X, Y, row = _generic_row(tuple(coordinates))
    return {dof: sp.expand(coef.subs({X: x, Y: y}, simultaneous=True)) for dof, coef in row.items()}


@functools.lru_cache(maxsize=None)
def _generic_row(dofs: tuple) -> tuple:
    """(X, Y, {dof: coefficient}) of the height of the point (X, Y) of a body with ``dofs``."""
    X, Y = sp.Dummy("x"), sp.Dummy("y")
    coordinates = {dof: sp.Dummy(dof) for dof in dofs}
    height = point_height(coordinates, X, Y)
    return X, Y, {dof: sp.expand(sp.diff(height, c)) for dof, c in coordinates.items()}
