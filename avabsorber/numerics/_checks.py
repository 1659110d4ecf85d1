"""Input checks shared by the runtime: types, shapes, finiteness, batch indices.

Every error names the argument, what was expected and what was given; errors
about individual members of a batch name their batch indices.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__: list = []  # private helpers

# The most working memory one call may ask for.  A mistyped step or length (dt = 1e-9 for 1e-3, a
# duration of 1e6 s) would otherwise ask the system for tens of gigabytes and get the process killed;
# it is refused by name instead, before anything is allocated.
_MEMORY_BUDGET = 2**30



def _indices(mask: np.ndarray, limit: int = 8) -> str:
    """The batch indices where ``mask`` is true, for messages."""
    mask = np.asarray(mask)
    if mask.ndim == 0:
        return "()" if mask else ""
    where = [tuple(int(i) for i in row) for row in np.argwhere(mask)[:limit]]
    text = ", ".join(str(w[0]) if len(w) == 1 else str(w) for w in where)
    more = int(mask.sum()) - len(where)
    return text + (f" and {more} more" if more > 0 else "")


def _at(mask: np.ndarray) -> str:
    """' at batch index/indices ...' or '' for an unbatched argument."""
    mask = np.asarray(mask)
    if mask.ndim == 0:
        return ""
    return f" at batch {'index' if mask.sum() == 1 else 'indices'} {_indices(mask)}"


def _described(value: object) -> str:
    """What was given, for messages: the type, and the dtype of arrays."""
    if value is None:
        return "None"
    if isinstance(value, np.ndarray):
        return f"an array of dtype {value.dtype}"
    return type(value).__name__


def _array(name: str, value: object, core: int, what: str = "", *, finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array with at least ``core`` trailing axes.

    Refuses None, complex, boolean, string and object data (numpy would drop an
    imaginary part with only a warning, or turn True into 1.0).  With
    ``finite`` (the default) NaN and inf are refused too, naming the batch
    indices; a solver with per-member outcomes passes ``finite=False`` and
    asks :func:`_nonfinite` instead.
    """
    if value is None:
        raise TypeError(f"{name} must be a real array{what}; got None")
    raw = value if isinstance(value, np.ndarray) else None
    if raw is None:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):  # ragged nested lists
            raise TypeError(f"{name} must be a real array{what}; got {_described(value)} "
                            "that is not a rectangular array") from None
    if raw.dtype.kind not in "iuf":
        kind = {"c": "complex", "b": "boolean", "O": "object", "U": "string", "S": "bytes"}.get(raw.dtype.kind)
        given = f"{kind} data (dtype {raw.dtype})" if kind else _described(value)
        raise TypeError(f"{name} must be a real array{what}; got {given}")
    a = np.asarray(raw, dtype=np.float64)
    if a.ndim < core:
        raise ValueError(
            f"{name} must have at least {core} dimensions{what}; got shape {a.shape}"
        )
    if finite:
        bad = _nonfinite(a, core)
        if bad.any():
            raise ValueError(f"{name} must be finite; it has NaN or inf{_at(bad)}")
    return a


def _nonfinite(a: np.ndarray, core: int) -> np.ndarray:
    """Mask over the batch axes: True where a member of ``a`` has a NaN or inf."""
    bad = ~np.isfinite(a)
    if not core:
        return bad
    # the core size spelled out: reshape(..., -1) cannot infer it for an empty batch
    return bad.reshape(a.shape[: a.ndim - core] + (int(np.prod(a.shape[a.ndim - core:])),)).any(axis=-1)


def _input_matrix(name: str, B: object, n: int, what: str = "q", *, finite: bool = True,
                  of: str = "A") -> np.ndarray:
    """An input matrix of shape (..., n, what) to match a state matrix of size n.

    ``what`` names its column count in the message ("m" for actuators, "q" for
    disturbances); ``finite`` is passed on to :func:`_array`.
    """
    B = _array(name, B, 2, finite=finite)
    if B.shape[-2] != n:
        raise ValueError(f"{name} must have shape (..., {n}, {what}) to match the {n} states of {of}; "
                         f"got {B.shape}")
    return B


def _output_matrix(name: str, C: object, n: int, *, finite: bool = True) -> np.ndarray:
    """An output matrix of shape (..., p, n) to match a state matrix of size n (``finite`` as in :func:`_array`)."""
    C = _array(name, C, 2, finite=finite)
    if C.shape[-1] != n:
        raise ValueError(f"{name} must have shape (..., p, {n}) to match the {n} states of A; got {C.shape}")
    return C


def _real_option(name: str, value: object, *, positive: bool = True) -> float:
    """A finite real option (a tolerance, a step): named errors, not numpy tracebacks."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        given = "None" if value is None else f"{_described(value)} {value!r}"
        raise TypeError(f"{name} must be a real number; got {given}")
    value = float(value)
    if not np.isfinite(value) or (positive and value <= 0):
        want = "finite and positive" if positive else "finite"
        raise ValueError(f"{name} must be {want}; got {value!r}")
    return value


def _positive(name: str, value: object) -> np.ndarray:
    """``value`` as a finite positive array (any shape): a speed, a mass, a delay."""
    a = _array(name, value, 0)  # refuses None, bool, str, complex, NaN and inf by name
    if (a <= 0).any():
        raise ValueError(f"{name} must be finite and positive; got {value!r}" if a.ndim == 0 else
                         f"{name} must be finite and positive; got {a.min():g} (its smallest)")
    return a


def _nonnegative(name: str, value: object) -> np.ndarray:
    """``value`` as a finite nonnegative array (any shape): a damping, a weight."""
    a = _array(name, value, 0)
    if (a < 0).any():
        raise ValueError(f"{name} must be finite and nonnegative; got {value!r}" if a.ndim == 0 else
                         f"{name} must be finite and nonnegative; got {a.min():g} (its smallest)")
    return a


def _count(name: str, value: object, minimum: int = 1) -> int:
    """``value`` as an int >= minimum (a Python or numpy integer, never a bool)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        word = "positive" if minimum == 1 else f">= {minimum}"
        raise ValueError(f"{name} must be a {word} integer; got {value!r}")
    return int(value)


def _flag(name: str, value: object) -> bool:
    """A boolean option; refuses strings such as 'no' that would be truthy."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False; got {_described(value)} {value!r}")
    return bool(value)


def _broadcast(named: dict, cores: dict) -> tuple:
    """Broadcast the batch axes of named arrays; return (arrays, batch shape).

    The arrays come back as read-only views (broadcast where needed; where
    every batch shape is already the same, plain views: ``np.broadcast_to``
    costs a few microseconds each, much of a single small solve).
    """
    shapes = [a.shape[: a.ndim - cores[k]] for k, a in named.items()]
    if all(s == shapes[0] for s in shapes):
        return {k: _readonly(a) for k, a in named.items()}, shapes[0]
    try:
        shape = np.broadcast_shapes(*shapes)
    except ValueError:
        desc = ", ".join(f"{k} {a.shape}" for k, a in named.items())
        raise ValueError(f"batch shapes do not broadcast: {desc}") from None
    out = {k: np.broadcast_to(a, shape + a.shape[a.ndim - cores[k]:]) for k, a in named.items()}
    return out, shape


def _batch(*arrays: np.ndarray) -> tuple:
    """The broadcast batch shape of stacks of matrices; () when they do not broadcast (refused later, by name)."""
    try:
        return np.broadcast_shapes(*(a.shape[:-2] for a in arrays))
    except ValueError:
        return ()


def _readonly(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


def _square(name: str, a: np.ndarray, n: int | None = None) -> int:
    """The size of square ``a`` (n x n, n >= 1, and the given n if any); a named error otherwise."""
    if a.shape[-1] != a.shape[-2] or (n is not None and a.shape[-1] != n):
        want = f"(..., {n}, {n})" if n is not None else "(..., n, n)"
        raise ValueError(f"{name} must have shape {want}; got {a.shape}")
    if a.shape[-1] == 0:
        raise ValueError(f"{name} must have at least one row and column (n >= 1); got shape {a.shape}")
    return a.shape[-1]


def _asymmetric(a: np.ndarray, rtol: float = 1e-10) -> np.ndarray:
    """Mask over the batch axes: True where a member is not symmetric (relative to its largest entry)."""
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - np.swapaxes(a, -1, -2)).max(axis=(-1, -2), initial=0.0)
        scale = np.maximum(np.abs(a).max(axis=(-1, -2), initial=0.0), np.finfo(float).tiny)
        return ~(diff <= rtol * scale)


def _symmetric(name: str, a: np.ndarray, rtol: float = 1e-10) -> None:
    bad = _asymmetric(a, rtol)
    if bad.any():
        raise ValueError(f"{name} must be symmetric{_at(bad)}")


def _transpose(a: np.ndarray) -> np.ndarray:
    return np.swapaxes(a, -1, -2)


def _fro(M: np.ndarray) -> np.ndarray:
    """Frobenius norm of each matrix of a stack."""
    return np.sqrt(np.einsum("...ij,...ij->...", M, M))


def _eigen_scale(A: np.ndarray) -> np.ndarray:
    """|det A|^(1/n), the geometric mean of |eigenvalues|, per matrix of a stack.

    The natural frequency scale of A: the doubling solvers use it as their
    Cayley shift.  Where A is singular (or nearly), the largest |entry| stands in.
    """
    n = A.shape[-1]
    sign, logdet = np.linalg.slogdet(A)
    scale = np.abs(A).max(axis=(-1, -2))
    p = np.exp(logdet / n)
    ok = (sign != 0) & np.isfinite(p) & (p > 1e-8 * scale)
    return np.where(ok, p, np.maximum(scale, 1.0))
