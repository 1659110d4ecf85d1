"""The paper the project reproduces, cited once for every side that quotes it.

A leaf module (it imports nothing), so that each side may read it without
breaking its import direction: the applications (the reproduction's data and
report, :mod:`avabsorber.apps.paper.data`) and the symbolic side
(:mod:`avabsorber.derive.paper`, the paper's printed equations), which never
imports the applications.
"""

__all__ = ["PAPER"]

PAPER = (
    "Reina, G. and Delle Rose, G. (2016) 'Active vibration absorber for automotive "
    "suspensions: a theoretical study', Int. J. Heavy Vehicle Systems 23(1), 21-39"
)
