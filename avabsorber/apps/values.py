"""Models named on the command line and the parameter values they are evaluated at.

``avabsorber compare`` and ``avabsorber plot`` take models as shipped names
(``absorber``) or as generated files (``my_car.py``, written by
``avabsorber derive``).  A generated file carries the model's equations but
no numbers, so the values come from a JSON file given with ``--values``::

    {
      "my_car.py": {"ms": 400.0, "mn": 40.0, "k": 25000.0, "c": 2500.0, "kp": 200000.0,
                    "rho1": 5e4, "rho2": 5e3},
      "absorber":  {"ms": 454.5, ...}
    }

Each key names one model as it was given on the command line, by its file
name (``my_car.py``) or by the model's ``NAME``; its value holds every
parameter and weight of that model (no more, no fewer), each a finite number.
A model of the equal-terms comparison (:func:`.compare.compared_models`:
the quarter-car layouts and the half and full cars) without an entry takes
its design there; any other model (a generated file, a shipped model the
comparison does not hold) without one is refused with the names it needs.
``compare`` evaluates a model of several road contacts whose positions are
recorded (a half or full car) at its values as it does the cars: with the
wheelbase delay at the comparison's speed.  For ``compare`` an entry that names no model given is
refused too (a typo would otherwise be ignored); ``plot`` and ``optimise``
take one model's entry from a file that may hold several, and refuse a file
without an entry for their model (a misspelt key would otherwise leave the
file unused).  A values file is a regular file of at most
:data:`MAX_VALUES_BYTES` (1 MiB), and no JSON object in it repeats a key.
"""

from __future__ import annotations

import json
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

__all__ = ["MAX_VALUES_BYTES", "ValuesError", "ModelSpec", "read_values", "resolve_models"]


class ValuesError(ValueError):
    """A model or a values file that the command line cannot use (one line, names the file and the entry)."""


@dataclass(frozen=True)
class ModelSpec:
    """A model named on the command line and, if given, its values from the ``--values`` file.

    ``values`` is None for a model of the comparison without an entry (its design there is used).
    """

    given: str
    model: object  # avabsorber.vehicle.model.Model
    values: dict | None


# A values file holds a few numbers per model: anything larger is not one (a log, a device, a mistake).
MAX_VALUES_BYTES = 2**20


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON (strict JSON has no NaN or Infinity)")


class _DuplicateKey(ValueError):
    pass


def _unique_object(pairs: list) -> dict:
    """A JSON object whose keys are distinct (``json`` keeps the last of two silently)."""
    out = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key)
        out[key] = value
    return out


def _read_text(path: Path) -> str:
    """The text of a regular file of at most MAX_VALUES_BYTES, read without following it forever."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ValuesError(f"--values {path}: no such file") from None
    except OSError as exc:
        raise ValuesError(f"--values {path}: cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ValuesError(f"--values {path}: is a folder, not a JSON file")
    if not stat.S_ISREG(info.st_mode):  # /dev/zero, a pipe, a socket: could be read forever
        raise ValuesError(f"--values {path}: not a regular file (a device, pipe or socket); give a JSON file")
    limit = f"at most {MAX_VALUES_BYTES // 2**10} KiB"
    if info.st_size > MAX_VALUES_BYTES:
        raise ValuesError(f"--values {path}: {info.st_size} bytes; a values file must be {limit}")
    try:
        with open(path, "rb") as fh:
            data = fh.read(MAX_VALUES_BYTES + 1)  # the file may grow after stat
    except OSError as exc:
        raise ValuesError(f"--values {path}: cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_VALUES_BYTES:
        raise ValuesError(f"--values {path}: more than {MAX_VALUES_BYTES} bytes; a values file must be {limit}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise ValuesError(f"--values {path}: not a UTF-8 text file") from None


def read_values(path) -> dict:
    """The ``--values`` file: ``{model: {name: float}}``, every number finite; a :class:`ValuesError` otherwise.

    The file must be a regular file of at most :data:`MAX_VALUES_BYTES` (1 MiB) and
    its objects must not repeat a key.
    """
    path = Path(path)
    text = _read_text(path)
    try:
        # Integers are read as floats: a 400-digit one becomes inf (refused below as not finite),
        # not an OverflowError.
        data = json.loads(text, parse_constant=_reject_constant, parse_int=float,
                          object_pairs_hook=_unique_object)
    except _DuplicateKey as exc:
        raise ValuesError(f"--values {path}: the key {exc.args[0]!r} appears twice in one object; "
                          "give each model and each value once") from None
    except RecursionError:
        raise ValuesError(f"--values {path}: nested too deeply; expected {{model: {{parameter or weight: "
                          "number}}") from None
    except ValueError as exc:
        raise ValuesError(f"--values {path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict) or not data:
        raise ValuesError(f"--values {path}: expected a JSON object {{model: {{parameter or weight: number}}}}; "
                          f"got {type(data).__name__}")
    out = {}
    for model, entry in data.items():
        if not isinstance(entry, dict):
            raise ValuesError(f"--values {path}: the entry of {model!r} must be an object "
                              f"{{parameter or weight: number}}; got {type(entry).__name__}")
        values = {}
        for name, value in entry.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                shown = repr(value) if not isinstance(value, float) or math.isfinite(value) else "a number too large"
                raise ValuesError(f"--values {path}: {model!r}: {name!r} must be a finite number; got {shown}")
            values[name] = float(value)
        out[model] = values
    return out


def _keys(given: str, model) -> tuple:
    """The names a values entry may use for a model: as given, its file name, its NAME."""
    keys = [given]
    if given.endswith(".py"):
        keys.append(os.path.basename(given))
    keys.append(model.name)
    return tuple(dict.fromkeys(keys))


def _load(given: str):
    from ..vehicle.models.model import load_model

    try:
        return load_model(given)
    except (ValueError, TypeError) as exc:
        raise ValuesError(str(exc)) from None


def _entry(spec_given: str, model, values: dict, path) -> dict | None:
    hits = [k for k in _keys(spec_given, model) if k in values]
    if len(hits) > 1:
        raise ValuesError(f"--values {path}: {', '.join(map(repr, hits))} all name the model {spec_given!r}; "
                          "give one entry")
    if not hits:
        return None
    entry = values[hits[0]]
    try:
        model.split_values(entry)
    except TypeError as exc:
        raise ValuesError(f"--values {path}: entry {hits[0]!r}: {exc}") from None
    return dict(entry)


def resolve_models(given, values_path=None, *, every_entry_used: bool = True) -> list:
    """Load each model of ``given`` (names or paths) and attach its values; a list of :class:`ModelSpec`.

    A model that is not one of the comparison's needs an entry in the
    ``values_path`` file; with ``every_entry_used`` every entry must name a
    model of ``given``.
    """
    from .compare import compared_models

    values = read_values(values_path) if values_path is not None else {}
    if len(set(given)) != len(given):
        raise ValuesError(f"a model is named twice: {', '.join(given)}")
    specs, used = [], set()
    for name in given:
        model = _load(name)
        entry = _entry(name, model, values, values_path)
        used.update(k for k in _keys(name, model) if k in values)
        if entry is None and values_path is not None and not every_entry_used:
            # one model taken from a shared file: a file without its entry (a misspelt key) would be ignored
            raise ValuesError(f"--values {values_path}: no entry for the model {name!r} (keyed "
                              f"{' or '.join(map(repr, _keys(name, model)))}); the file's entries are "
                              f"{', '.join(map(repr, values))}, none of which names it")
        if entry is None and name not in compared_models():
            needed = ", ".join(model.parameters + model.weights)
            hint = f"--values {values_path} has no entry for it" if values_path else "give --values FILE.json"
            what = "a generated file" if name.endswith(".py") else "not a model of the equal-terms comparison"
            raise ValuesError(f"model {name!r} is {what} and has no parameter values: {hint} "
                              f"(an object {{\"{os.path.basename(name)}\": {{...}}}} with {needed})")
        specs.append(ModelSpec(name, model, entry))
    unused = sorted(set(values) - used)
    if unused and every_entry_used:
        raise ValuesError(f"--values {values_path}: {', '.join(map(repr, unused))} names no model given "
                          f"(given: {', '.join(given)})")
    return specs
