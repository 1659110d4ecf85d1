"""The command line's folder arguments, shared by every command and by ``derive`` (a plug-in).

It sits at the top of the package, beside neither layer, so that the symbolic
side (:mod:`avabsorber.derive`) takes the same ``--out`` rule without
importing the applications.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["out_folder"]


def out_folder(text: str) -> Path:
    """An argparse type for --out: a non-empty path (an empty one would silently mean the current folder).

    Every command's --out takes it, ``derive``'s included.
    """
    if not text.strip():
        raise argparse.ArgumentTypeError(f"must name a folder; got {text!r}")
    return Path(text)
