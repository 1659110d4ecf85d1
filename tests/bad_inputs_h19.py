"""Bad inputs of the second derivation route's helpers (derive/lagrange.py), used by the tests.

Cheap at import: layouts and matrices are built inside the lambdas.
"""

import functools

import pytest

__all__ = ["CASES"]


@functools.lru_cache(maxsize=None)
def _absorber():
    from avabsorber.derive.layouts.absorber import LAYOUT

    return LAYOUT


def _ssl(matrices):
    from avabsorber.derive.lagrange import state_space_lagrange

    return state_space_lagrange(_absorber(), matrices=matrices)


def _of(name):
    from avabsorber.derive.lagrange import lagrange_matrices
    from derive_cache import layout

    return lagrange_matrices(layout(name))


CASES = [
    pytest.param(lambda: _ssl(_of("conventional")), ValueError,
                 r"matrices must be lagrange_matrices\(layout\) of layout 'absorber'.*got shapes \[\(2, 2\)",
                 id="lagrange-matrices-of-another-layout"),
    pytest.param(lambda: _ssl(_of("absorber")[:2]), ValueError, r"\(M, F, K\) of shapes \(3, 3\)",
                 id="lagrange-matrices-missing-K"),
    pytest.param(lambda: _ssl("MFK"), ValueError, r"got shapes None", id="lagrange-matrices-not-a-tuple"),
]
