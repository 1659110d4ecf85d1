"""The paper's printed equations, transcribed once as data.

Source: Reina, G. and Delle Rose, G. (2016) "Active vibration absorber for
automotive suspensions: a theoretical study", Int. J. Heavy Vehicle Systems
23(1), 21-39.  Equation numbers are the paper's.  Entries are kept as the
strings printed in the paper (in SymPy syntax) and parsed on demand, so the
transcription can be read against the page; :func:`printed` returns them as
SymPy objects in the symbols of the derivation.

Absolute coordinates ``zs, zn, zd`` and the road elevation ``h`` are functions
of time ``t``; ``D(x)`` and ``DD(x)`` denote the first and second time
derivative.
"""

from __future__ import annotations

import sympy as sp

from avabsorber.citations import PAPER as CITATION

from .equations import TIME

__all__ = ["CITATION", "PRINTED", "printed"]

# Each entry: (equation number(s), the printed object).
PRINTED = {
    # Eqs. (1)-(3), written as "left side - right side".
    "eoms": (
        "(1)-(3)",
        (
            "ms*DD(zs) + k*(zs - zn) + kd*(zs - zd) + c*(D(zs) - D(zn)) + cd*(D(zs) - D(zd)) - (-u)",
            "mn*DD(zn) - k*(zs - zn) - c*(D(zs) - D(zn)) + kp*(zn - h)",
            "md*DD(zd) + kd*(zd - zs) + cd*(D(zd) - D(zs)) - u",
        ),
    ),
    "A": (
        "(7)",
        (
            ("0", "1", "0", "-1", "0", "0"),
            ("-k/ms", "-(c + cd)/ms", "0", "c/ms", "kd/ms", "cd/ms"),
            ("0", "0", "0", "1", "0", "0"),
            ("k/mn", "c/mn", "-kp/mn", "-c/mn", "0", "0"),
            ("0", "-1", "0", "0", "0", "1"),
            ("0", "cd/md", "0", "0", "-kd/md", "-cd/md"),
        ),
    ),
    "B1": ("(7)", (("0",), ("0",), ("-1",), ("0",), ("0",), ("0",))),
    "B2": ("(7)", (("0",), ("-1/ms",), ("0",), ("0",), ("0",), ("1/md",))),
    "Q": (
        "(14)",
        (
            ("k**2/ms**2 + rho1", "k*(c + cd)/ms**2", "0", "-k*c/ms**2", "-k*kd/ms**2", "-k*cd/ms**2"),
            ("k*(c + cd)/ms**2", "(c + cd)**2/ms**2", "0", "-(c**2 + c*cd)/ms**2", "-kd*(c + cd)/ms**2", "-(cd**2 + c*cd)/ms**2"),
            ("0", "0", "rho2", "0", "0", "0"),
            ("-k*c/ms**2", "-(c**2 + c*cd)/ms**2", "0", "c**2/ms**2", "kd*c/ms**2", "c*cd/ms**2"),
            ("-k*kd/ms**2", "-kd*(c + cd)/ms**2", "0", "kd*c/ms**2", "kd**2/ms**2", "kd*cd/ms**2"),
            ("-k*cd/ms**2", "-(cd**2 + c*cd)/ms**2", "0", "c*cd/ms**2", "kd*cd/ms**2", "cd**2/ms**2"),
        ),
    ),
    "N": ("(14)", (("k/ms**2",), ("(c + cd)/ms**2",), ("0",), ("-c/ms**2",), ("-kd/ms**2",), ("-cd/ms**2",))),
    "R": ("(14)", (("1/ms**2 + rho3",),)),
}


def printed(key: str, symbols: dict) -> object:
    """The printed object ``key`` of :data:`PRINTED` in the given symbols.

    Matrices come back as :class:`sympy.Matrix`; the equations of motion as a
    list of expressions in the functions ``symbols["zs"]`` etc.
    """
    _, entries = PRINTED[key]
    t = symbols[TIME]
    local = dict(symbols)
    local["D"] = lambda e: sp.diff(e, t)
    local["DD"] = lambda e: sp.diff(e, t, 2)
    if key == "eoms":
        return [sp.sympify(e, locals=local) for e in entries]
    return sp.Matrix([[sp.sympify(e, locals=local) for e in row] for row in entries])
