"""The checking and solving helpers that every generated model module imports.

A module written by ``avabsorber derive`` (``avabsorber/generated/*.py`` or a
user's ``derive LAYOUT --out DIR``) prints its model's matrices and imports
everything else from here: the checks of its arguments (types, ranges,
broadcasting), the refusal of non-finite results naming the parameter to
blame, the ``wrt=`` names of the derivative functions and, for models whose
mass matrix is not diagonal (inerters), the numerical solve of M G = F.  The
helpers are written once, here, instead of in every generated file.

Each generated module passes its own ``_RULES``, a mapping from each
parameter or weight name to ``(rule, kind, unit)`` (``rule`` is
``"positive"`` or ``"nonnegative"``), which the messages quote.

Versioning
----------
A generated module records the :data:`SUPPORT_API` it was rendered against
(a line ``SUPPORT_API = <n>``).  :func:`avabsorber.vehicle.contract.check_support`
reads that line from the file's text before the module is imported, so a file
rendered against another version of these helpers (or before they existed) is
refused with a message to regenerate it rather than failing on import.  Bump
:data:`SUPPORT_API` on any change to the names or the signatures below; the
templates then render the new number and ``avabsorber derive --check``
reports every generated file as stale.

numpy only: the runtime never imports SymPy.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

__all__ = [
    "SUPPORT_API",
    "TINY",
    "HUGE",
    "RCOND",
    "DLEFT",
    "DRIGHT",
    "DMIDDLE",
    "real",
    "batch",
    "refuse",
    "blame",
    "finish",
    "wanted",
    "solve",
    "masses",
    "solved",
    "derivative_solve",
    "ill_conditioned",
    "vectors",
    "columns",
]

SUPPORT_API = 2
# Magnitudes whose squares and reciprocals of squares are finite floats.
TINY, HUGE = 1e-150, 1e150
# M is symmetric positive definite for valid parameters; below this reciprocal
# condition number the solve for G would lose more than about 8 digits.
RCOND = 1e-8
# The derivatives of Q = C' W C (W = diag(w), w of shape (p, 1)) over batch-last arrays, the axis P
# (z) leading: dC' W C, C' W dC and C' dW C.
DLEFT = "zip...,ik...,iq...->zpq..."
DRIGHT = "ip...,ik...,ziq...->zpq..."
DMIDDLE = "ip...,zik...,iq...->zpq..."


def real(rules: Mapping, name: str, value: object) -> np.ndarray:
    """``value`` as a float64 array, or a TypeError naming ``name``.

    None, bools and complex numbers are refused, also inside lists, rather
    than read as nan, 1.0 or their real part.
    """
    rule, kind, unit = rules[name]
    expected = f"{name} must be a real number or an array of them ({kind}, {unit})"
    if value is None:
        raise TypeError(f"{expected}; got None")
    if (isinstance(value, np.ndarray) and type(value) is not np.ndarray
            and np.ma.isMaskedArray(value) and np.ma.is_masked(value)):
        # numpy.asarray would drop the mask and use the hidden values.
        raise TypeError(f"{expected}; got a masked array with masked entries (fill or drop them)")
    # Lists, tuples and object arrays: every item is checked, as numpy would read
    # None as nan, True as 1.0 and the string "1.5" as 1.5.
    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.dtype == object):
        try:
            items = np.asarray(value, dtype=object)
        except ValueError:
            raise TypeError(f"{expected}; got a ragged {type(value).__name__}") from None
        for index, item in np.ndenumerate(items):
            if item is None or isinstance(item, (bool, np.bool_, complex, np.complexfloating,
                                                 str, bytes, list, tuple)):
                at = f" at index {index}" if index else ""
                raise TypeError(f"{expected}; got {item!r:.40}{at}")
    array = np.asarray(value)
    dtype = array.dtype
    if dtype.kind not in "fiuO":
        what = f"array of dtype {dtype}" if isinstance(value, np.ndarray) else type(value).__name__
        raise TypeError(f"{expected}; got {what} {value!r:.60}")
    try:
        return array.astype(np.float64, copy=False)
    except OverflowError:
        raise ValueError(f"{name} must be finite ({kind}, {unit}); got {value!r:.60}") from None
    except (TypeError, ValueError):
        raise TypeError(f"{expected}; got {type(value).__name__} {value!r:.60}") from None


def batch(rules: Mapping, names: tuple, values: tuple) -> tuple:
    """Check named parameters and return them as float64 arrays and their batch shape."""
    arrays = [real(rules, name, value) for name, value in zip(names, values)]
    if all(a.ndim == 0 for a in arrays):
        # One design: its values checked as Python floats, a ufunc per value costing more than the model.
        for name, array in zip(names, arrays):
            x = float(array)
            if not (x > 0 if rules[name][0] == "positive" else x >= 0) or x == np.inf:
                refuse(rules, name, array, np.True_)
        return arrays, ()
    for name, array in zip(names, arrays):
        bad = ~np.isfinite(array)
        bad |= ~(array > 0) if rules[name][0] == "positive" else ~(array >= 0)
        if bad.any():
            refuse(rules, name, array, bad)
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = ", ".join(f"{n} {a.shape}" for n, a in zip(names, arrays))
        raise ValueError(f"parameters do not broadcast to one batch shape: {shapes}") from None
    return arrays, shape


def refuse(rules: Mapping, name: str, array: np.ndarray, bad: np.ndarray) -> None:
    """Raise the error for the first value of ``array`` marked in ``bad`` (not finite or out of its range)."""
    rule, kind, unit = rules[name]
    where = tuple(int(i) for i in np.argwhere(bad)[0]) if array.ndim else ()
    got = array[where] if array.ndim else array
    raise ValueError(
        f"{name} must be finite and {rule} ({kind}, {unit}); got {float(got)!r}"
        + (f" at index {where}" if array.ndim else "")
    )


def blame(rules: Mapping, function: str, label: str, names: tuple, arrays: list, shape: tuple,
          bad: np.ndarray) -> str:
    """The message for a non-finite result: the parameter most out of range."""
    lead = tuple(range(bad.ndim - len(shape)))
    where = tuple(int(i) for i in np.argwhere(bad.any(axis=lead))[0]) if shape else ()
    values = [(n, float(np.broadcast_to(a, shape)[where])) for n, a in zip(names, arrays)]
    nonzero = [(n, v) for n, v in values if v != 0]
    out = [(n, v) for n, v in nonzero if not TINY < abs(v) < HUGE]
    name, value = (out or sorted(nonzero, key=lambda nv: -abs(np.log10(abs(nv[1])))) or values)[0]
    rule, kind, unit = rules[name]
    at = f" at batch index {where}" if shape else ""
    return (
        f"{function}: {label} is not finite{at}: {name} = {value!r} is out of range "
        f"({kind}, {unit}); expected {name} and the other parameters with magnitudes "
        f"between {TINY:g} and {HUGE:g}, so that their products and reciprocals are finite"
    )


def finish(rules: Mapping, function: str, names: tuple, arrays: list, shape: tuple, results: tuple) -> tuple:
    """Refuse non-finite results, naming the parameter; return batch-first views.

    Entries are computed batch-last, where each one is a contiguous write;
    the views (*S, rows, cols) (and (*S, P, rows, cols) of the derivatives)
    cost nothing, and numpy's stacked linear algebra accepts them.
    ``results`` holds ``(label, matrix)`` pairs.
    """
    for label, matrix in results:
        # One pass first: an inf or NaN entry makes the sum non-finite (a finite sum that
        # overflows only sends the matrix to the exact test).
        with np.errstate(all="ignore"):
            total = matrix.sum()
        if np.isfinite(total):
            continue
        bad = ~np.isfinite(matrix)
        if bad.any():
            raise ValueError(blame(rules, function, label, names, arrays, shape, bad))
    return tuple(np.moveaxis(matrix, tuple(range(matrix.ndim - len(shape))),
                             tuple(range(-(matrix.ndim - len(shape)), 0)))
                 for label, matrix in results)


def wanted(function: str, wrt: object, names: tuple) -> tuple:
    """``(names, count)``: the names ``wrt`` asks to differentiate by (all of ``names`` for None).

    The count is returned too, as a layout parameter named like a builtin
    (``len``) would shadow it in the function that asks.
    """
    if wrt is None:
        return tuple(names), len(names)
    expected = f"{function}: wrt must be a sequence of names from {', '.join(names)}"
    if isinstance(wrt, str):
        wrt = (wrt,)
    if isinstance(wrt, (bytes, dict, set, frozenset)) or not hasattr(wrt, "__iter__"):
        raise TypeError(f"{expected}; got {type(wrt).__name__} {wrt!r:.60}")
    items = tuple(wrt)
    for item in items:
        if not isinstance(item, str):
            raise TypeError(f"{expected}; got the item {item!r:.40} of type {type(item).__name__}")
    # A str subclass (numpy.str_) is read by its characters, not by its own __eq__ or __hash__.
    items = tuple(str.__str__(item) for item in items)
    for item in items:
        if item not in names:
            raise ValueError(f"{expected}; got {item!r:.40}, which is not one of them")
    twice = sorted({item for item in items if items.count(item) > 1})
    if twice:
        raise ValueError(f"{expected}, each once; got {', '.join(map(repr, twice))} more than once")
    return items, len(items)


def solve(rules: Mapping, function: str, names: tuple, arrays: list, shape: tuple, M: np.ndarray,
          F: np.ndarray) -> np.ndarray:
    """G = M^-1 F per batch entry, from batch-last (nb, nb, *S) and (nb, k, *S) arrays.

    An entry whose M is singular or ill-conditioned (reciprocal condition
    number lambda_min/lambda_max of the symmetric M below :data:`RCOND`, e.g.
    inertances 1e9 times the masses) is refused with an error naming its
    batch index and its masses and inertances: its G would be inaccurate,
    not just imprecise.  An entry whose M is not finite gives nan, which
    :func:`finish` reports with the parameter to blame.
    """
    Mb, finite = masses(M)
    eig = np.linalg.eigvalsh(Mb)
    rcond = eig[..., 0] / eig[..., -1]
    bad = finite & ~(rcond >= RCOND)
    if bad.any():
        raise ValueError(ill_conditioned(rules, function, names, arrays, shape, bad, rcond))
    G = solved(Mb, finite, np.moveaxis(F, (0, 1), (-2, -1)))
    return np.moveaxis(G, (-2, -1), (0, 1))


def masses(M: np.ndarray) -> tuple:
    """(M batch-first with the identity where M is not finite, the mask of the finite entries)."""
    Mb = np.moveaxis(M, (0, 1), (-2, -1))
    finite = np.isfinite(Mb).all(axis=(-2, -1))
    return np.where(finite[..., None, None], Mb, np.eye(Mb.shape[-1])), finite


def solved(Mb: np.ndarray, finite: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """M^-1 rhs for batch-first stacks (``rhs`` may lead with more axes), NaN where M is not finite."""
    return np.where(finite[..., None, None], np.linalg.solve(Mb, rhs), np.nan)


def derivative_solve(M: np.ndarray, G: np.ndarray, dM: np.ndarray, dF: np.ndarray) -> np.ndarray:
    """dG = M^-1 (dF - dM G) for every name at once, from batch-last arrays (M checked by :func:`solve`).

    ``dM`` and ``dF`` have the leading axis P of the names, (P, nb, nb, *S) and (P, nb, k, *S);
    so has the result, (P, nb, k, *S).
    """
    Mb, finite = masses(M)
    rhs = np.moveaxis(dF - np.einsum("zik...,kj...->zij...", dM, G), (1, 2), (-2, -1))
    return np.moveaxis(solved(Mb, finite, rhs), (-2, -1), (1, 2))


def ill_conditioned(rules: Mapping, function: str, names: tuple, arrays: list, shape: tuple,
                    bad: np.ndarray, rcond: np.ndarray) -> str:
    """The message for a singular or ill-conditioned mass matrix at the first bad batch entry."""
    where = tuple(int(i) for i in np.argwhere(bad)[0]) if shape else ()
    values = ", ".join(f"{n} = {float(np.broadcast_to(a, shape)[where])!r}"
                       for n, a in zip(names, arrays) if rules[n][1] in ("mass", "inertance"))
    at = f" at batch index {where}" if shape else ""
    return (
        f"{function}: the mass matrix M (masses and inertances) is singular or too ill-conditioned "
        f"to solve{at}: reciprocal condition number {float(rcond[where]):.3g} < {RCOND:g} with "
        f"{values}; expected inertances less than about 1e8 times the masses"
    )


def vectors(function: str, shape: tuple, specs: tuple, values: tuple) -> tuple:
    """State-like arguments (states, controls, element deflections ...) checked; ``(arrays, shape)``.

    ``specs`` holds ``(name, size, what, unit)`` per argument: each value must be
    real and finite with last axis ``size`` (``(*S, size)``); ``shape`` is the
    parameters' batch shape, and the shape returned is that of all of them
    broadcast together (without the last axes).
    """
    arrays = []
    for (name, size, what, unit), value in zip(specs, values):
        array = real({name: ("", what, unit)}, name, value)
        if array.ndim == 0 or array.shape[-1] != size:
            raise ValueError(f"{function}: {name} must have shape (..., {size}) ({what}, {unit}); "
                             f"got shape {array.shape}")
        if not np.isfinite(array).all():
            where = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
            raise ValueError(f"{function}: {name} must be finite ({what}, {unit}); got "
                             f"{float(array[where])!r} at index {where}")
        arrays.append(array)
    try:
        full = np.broadcast_shapes(shape, *(a.shape[:-1] for a in arrays))
    except ValueError:
        shapes = ", ".join(f"{s[0]} {a.shape}" for s, a in zip(specs, arrays))
        raise ValueError(f"{function}: the arguments do not broadcast with the parameters' batch shape "
                         f"{shape}: {shapes}") from None
    return arrays, full


def columns(function: str, label: str, shape: tuple, items: tuple) -> np.ndarray:
    """The elementwise results ``items`` (one per element) stacked on a last axis, shape (*shape, J).

    A non-finite entry (an overflow of the element law) is refused naming ``label``.
    """
    out = np.empty(shape + (len(items),))
    for j, item in enumerate(items):
        out[..., j] = item
    if not np.isfinite(out).all():
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(out))[0])
        raise ValueError(f"{function}: {label} is not finite at index {where} (element {where[-1]}): "
                         "the deflections, rates or element parameters are out of range")
    return out
