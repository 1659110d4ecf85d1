"""Bad inputs of the applications and the command line (AREA=apps), as data for tests/test_bad_inputs.py.

Nothing expensive at import: the files the cases need are made on first use
(functools.lru_cache) and no case computes a reproduction or a comparison.
The command-line cases run ``main`` in-process and raise :class:`Refused`
with the exit status and the one line on standard error.
"""

import contextlib
import io
import tempfile
from functools import lru_cache
from pathlib import Path

import pytest
import numpy as np


class Refused(Exception):
    """A command that ended with a non-zero exit status: 'exit N: <stderr>'."""


@lru_cache(maxsize=None)
def _folder() -> Path:
    """A folder holding a regular file, a folder named like a result and a finished report."""
    root = Path(tempfile.mkdtemp(prefix="avabsorber-bad-inputs-"))
    (root / "a_file").write_text("mine")
    (root / "folder_named_like_results" / "report.json").mkdir(parents=True)
    (root / "done").mkdir()
    (root / "done" / "report.json").write_text("{}")
    (root / "broken_link").symlink_to(root / "no_such_folder")
    return root


def _cli(*args):
    from avabsorber.apps.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main([str(a) for a in args])
    raise Refused(f"exit {code}: {err.getvalue().strip()}")


@lru_cache(maxsize=None)
def _user_files() -> Path:
    """A generated file copied out as a user's model and values files, good and bad (no computation)."""
    import json
    import shutil

    import avabsorber as av

    root = Path(tempfile.mkdtemp(prefix="avabsorber-bad-values-"))
    shutil.copy(av.load_model("conventional").module.__file__, root / "my_car.py")
    good = {"ms": 400.0, "mn": 40.0, "k": 25000.0, "c": 2500.0, "kp": 200000.0, "rho1": 5e4, "rho2": 5e3}
    files = {
        "good.json": {"my_car.py": good},
        "missing_k.json": {"my_car.py": {k: v for k, v in good.items() if k != "k"}},
        "extra.json": {"my_car.py": good | {"zeta": 0.3}},
        "text_value.json": {"my_car.py": good | {"ms": "heavy"}},
        "typo.json": {"my_car.py": good, "absorbr": {}},
        "twice.json": {"my_car.py": good, "conventional": good},
        "not_object.json": [1, 2],
        "entry_list.json": {"my_car.py": [400.0]},
    }
    for name, data in files.items():
        (root / name).write_text(json.dumps(data))
    (root / "nan.json").write_text('{"my_car.py": {"ms": NaN}}')
    (root / "broken.json").write_text('{"my_car.py": ')
    (root / "huge_int.json").write_text('{"my_car.py": {"ms": 1' + "0" * 400 + "}}")
    (root / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (root / "duplicate.json").write_text('{"my_car.py": {"ms": 400.0, "ms": 450.0}}')
    (root / "duplicate_model.json").write_text('{"absorber": {}, "absorber": {}}')
    (root / "large.json").write_text('{"my_car.py": {"ms": 400.0}}' + " " * (2**20))
    (root / "misspelt.json").write_text(json.dumps({"absorbr": {"ms": 454.5}}))
    return root


def _claim(key):
    from avabsorber.apps.paper.data import claim

    return claim(key)


def _reproduce(**kwargs):
    from avabsorber.apps.paper.reproduce import reproduce

    return reproduce(**kwargs)


def _reading(**fields):
    from avabsorber.apps.paper.readings import Reading

    return Reading(**fields)


def _compute(**kwargs):
    from avabsorber.apps.paper.compute import compute

    return compute(**kwargs)


def _search(**kwargs):
    from avabsorber.apps.paper.search import search

    return search(**kwargs)


def _compare(xi):
    from avabsorber.apps.compare import compare_layouts

    return compare_layouts(xi=xi)


def _check(out, force=False):
    from avabsorber.apps.figures import FIGURES
    from avabsorber.apps.results import check_writable

    return check_writable(out, [*FIGURES, "report.md", "report.json"], force)


def _results_folder(out):
    from avabsorber.apps.results import results_folder

    with results_folder(out, ["report.json"]):
        raise AssertionError("results_folder accepted a folder it must refuse")


def _u(name):
    return _user_files() / name


def _resolve(given, values=None):
    from avabsorber.apps.values import resolve_models

    return resolve_models(given, values)


def _response(**kwargs):
    import avabsorber as av
    from avabsorber.apps.plot import model_response

    values = {"ms": 400.0, "mn": 40.0, "k": 25000.0, "c": 2500.0, "kp": 200000.0, "rho1": 5e4, "rho2": 5e3}
    return model_response(av.load_model("conventional"), values, **kwargs)


CASES = [
    # --values files that are not a small, regular, flat JSON object
    pytest.param(lambda: _cli("plot", "absorber", "--values", _u("huge_int.json"), "--out", _folder() / "new"),
                 Refused, r"exit 2: .*huge_int.json: 'my_car.py': 'ms' must be a finite number; got a number too large",
                 id="cli-values-400-digit-integer"),
    pytest.param(lambda: _cli("plot", "absorber", "--values", _u("deep.json"), "--out", _folder() / "new"),
                 Refused, r"exit 2: .*deep.json: nested too deeply; expected \{model: \{parameter or weight: "
                 r"number\}\}$", id="cli-values-nested-too-deeply"),
    pytest.param(lambda: _cli("plot", "absorber", "--values", "/dev/zero", "--out", _folder() / "new"),
                 Refused, r"exit 2: .*--values /dev/zero: not a regular file \(a device, pipe or socket\)",
                 id="cli-values-device"),
    pytest.param(lambda: _cli("plot", "absorber", "--values", _u("large.json"), "--out", _folder() / "new"),
                 Refused, r"exit 2: .*large.json: 1048604 bytes; a values file must be at most 1024 KiB",
                 id="cli-values-too-large"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("duplicate.json")), ValueError,
                 r"duplicate.json: the key 'ms' appears twice in one object", id="values-duplicate-key"),
    pytest.param(lambda: _resolve(["absorber"], _u("duplicate_model.json")), ValueError,
                 r"duplicate_model.json: the key 'absorber' appears twice", id="values-duplicate-model"),
    pytest.param(lambda: _cli("plot", "absorber", "--values", _u("misspelt.json"), "--out", _folder() / "new"),
                 Refused, r"exit 2: avabsorber plot: --values .*misspelt.json: no entry for the model 'absorber' "
                 r"\(keyed 'absorber'\); the file's entries are 'absorbr', none of which names it",
                 id="cli-plot-values-misspelt-entry"),
    pytest.param(lambda: _cli("optimise", "absorber", "--vary", "c", "--values", _u("misspelt.json")),
                 Refused, r"exit 2: avabsorber optimise: --values .*no entry for the model 'absorber'",
                 id="cli-optimise-values-misspelt-entry"),
    pytest.param(lambda: _claim("C99"), KeyError, "claim must be one of C1, .*C13; got 'C99'", id="claim-unknown"),
    pytest.param(lambda: _claim(7), KeyError, "claim must be one of .*got 7", id="claim-by-position"),
    pytest.param(lambda: _claim("C11").threshold("very_much"), KeyError, "claim C11 has no threshold 'very_much'",
                 id="claim-threshold-unknown"),
    pytest.param(lambda: _reproduce(realisations=0), ValueError, "realisations must be a positive integer.*got 0",
                 id="reproduce-realisations-zero"),
    pytest.param(lambda: _reproduce(realisations=-5), ValueError, "realisations must be a positive integer",
                 id="reproduce-realisations-negative"),
    pytest.param(lambda: _reproduce(realisations=2.5), ValueError, "realisations must be a positive integer.*2.5",
                 id="reproduce-realisations-float"),
    pytest.param(lambda: _reproduce(realisations=True), ValueError, "realisations must be a positive integer",
                 id="reproduce-realisations-bool"),
    pytest.param(lambda: _reproduce(realisations="20"), ValueError, "realisations must be a positive integer.*'20'",
                 id="reproduce-realisations-str"),
    pytest.param(lambda: _reproduce(realisations=10**9), ValueError,
                 "realisations must be a positive integer .* of at most 2000; got 1000000000",
                 id="reproduce-realisations-too-many"),
    pytest.param(lambda: _reproduce(progress="yes"), TypeError,
                 r"progress must be True, False, None or a callable\(message\); got 'yes'", id="reproduce-progress-str"),
    pytest.param(lambda: _search(realisations=0), ValueError, "realisations must be a positive integer.*got 0",
                 id="search-realisations-zero-before-any-work"),
    pytest.param(lambda: _search(progress=True), TypeError, r"progress must be None or a callable\(message\); got True",
                 id="search-progress-not-callable"),
    pytest.param(lambda: _compute(progress="yes"), TypeError, r"progress must be None or a callable\(message\)",
                 id="compute-progress-not-callable"),
    pytest.param(lambda: _reading(rho1=10**400), ValueError, "Reading: rho1 must be a finite positive number",
                 id="reading-rho1-overflow"),
    pytest.param(lambda: _reading(rho2=0), ValueError, "Reading: rho2 must be a finite positive number; got 0",
                 id="reading-rho2-zero"),
    pytest.param(lambda: _reading(rho3=True), ValueError, "Reading: rho3 must be a finite nonnegative number; got True",
                 id="reading-rho3-bool"),
    pytest.param(lambda: _reading(intensity="psd"), KeyError, "intensity must be one of 2piGrV, GrV, iso, "
                 "sample_variance; got 'psd'", id="reading-intensity-unknown"),
    pytest.param(lambda: _reproduce(alternatives="yes"), TypeError, "alternatives must be True or False; got 'yes'",
                 id="reproduce-alternatives-not-bool"),
    pytest.param(lambda: _reproduce(limits="yes"), TypeError, "limits must be True or False; got 'yes'",
                 id="reproduce-limits-not-bool"),
    pytest.param(lambda: _compare([]), ValueError, "xi must be a non-empty 1-D", id="compare-xi-empty"),
    pytest.param(lambda: _compare([[0.2, 0.3]]), ValueError, r"xi must be a non-empty 1-D.*\(1, 2\)",
                 id="compare-xi-2d"),
    pytest.param(lambda: _compare([0.2, -0.1]), ValueError, "xi .* must be finite and positive", id="compare-xi-negative"),
    pytest.param(lambda: _compare([0.2, float("nan")]), ValueError, "xi .* must be finite and positive",
                 id="compare-xi-nan"),
    pytest.param(lambda: _compare(["low"]), ValueError, "xi must be a 1-D sequence", id="compare-xi-text"),
    pytest.param(lambda: _check(_folder() / "a_file"), FileExistsError, "is a file, not a folder",
                 id="results-out-is-a-file"),
    pytest.param(lambda: _check(_folder() / "a_file" / "results"), NotADirectoryError,
                 "lies below .*a_file, which is a file", id="results-out-below-a-file"),
    pytest.param(lambda: _check(_folder() / "folder_named_like_results", force=True), IsADirectoryError,
                 r"holds folders named like the results \(report.json\)", id="results-name-is-a-folder"),
    pytest.param(lambda: _check(_folder() / "done"), FileExistsError, "already holds report.json; use --force",
                 id="results-exist-without-force"),
    pytest.param(lambda: _results_folder(_folder() / "a_file"), FileExistsError, "is a file, not a folder",
                 id="results-folder-onto-a-file"),
    pytest.param(lambda: _cli("reproduce", "--out", _folder() / "a_file"), Refused,
                 "exit 1: avabsorber reproduce: --out .*a_file is a file, not a folder", id="cli-reproduce-onto-file"),
    pytest.param(lambda: _cli("reproduce", "--out", _folder() / "a_file" / "x"), Refused,
                 "exit 1: avabsorber reproduce: --out .* which is a file", id="cli-reproduce-below-file"),
    pytest.param(lambda: _cli("reproduce", "--out", _folder() / "folder_named_like_results", "--force"), Refused,
                 "exit 1: .*holds folders named like the results", id="cli-reproduce-onto-folder"),
    pytest.param(lambda: _cli("reproduce", "--out", _folder() / "done"), Refused,
                 "exit 1: .*already holds report.json; use --force", id="cli-reproduce-existing"),
    pytest.param(lambda: _cli("compare", "--out", _folder() / "a_file"), Refused,
                 "exit 1: avabsorber compare: --out .*a_file is a file, not a folder", id="cli-compare-onto-file"),
    pytest.param(lambda: _cli("compare", "--out", _folder() / "a_file" / "x"), Refused,
                 "exit 1: avabsorber compare: .*which is a file", id="cli-compare-below-file"),
    pytest.param(lambda: _cli("reproduce", "--frobnicate"), Refused, "exit 2: usage: avabsorber",
                 id="cli-unknown-option"),
    pytest.param(lambda: _cli("frobnicate"), Refused, "exit 2: usage: avabsorber", id="cli-unknown-command"),
    pytest.param(lambda: _cli(), Refused, "exit 2: usage: avabsorber", id="cli-no-command"),
    pytest.param(lambda: _cli("compare", "--out", _folder() / "broken_link"), Refused,
                 r"exit 1: avabsorber compare: --out .*broken_link is a symbolic link to .*no_such_folder, which does "
                 "not exist", id="cli-out-broken-symlink"),
    pytest.param(lambda: _cli("reproduce", "--out", ""), Refused, r"exit 2: usage: (.|\n)*--out: must name a folder; got ''",
                 id="cli-out-empty"),
    # compare and plot: models and their --values (usage errors: exit 2, one line)
    pytest.param(lambda: _cli("compare", _u("my_car.py"), "--out", _folder() / "new"), Refused,
                 r"exit 2: avabsorber compare: model .*my_car.py' is a generated file and has no parameter values: "
                 r"give --values FILE.json .*ms, mn, k, c, kp, rho1, rho2", id="cli-compare-user-model-without-values"),
    pytest.param(lambda: _cli("compare", _folder() / "no_such_model.py", "--out", _folder() / "new"), Refused,
                 r"exit 2: avabsorber compare: model must be one of .* \(no such file\)", id="cli-compare-no-such-file"),
    pytest.param(lambda: _cli("compare", "absorber", "--values", _u("none.json"), "--out", _folder() / "new"),
                 Refused, r"exit 2: .*--values .*none.json: no such file", id="cli-compare-values-missing"),
    pytest.param(lambda: _cli("compare", "--values", _u("good.json"), "--out", _folder() / "new"), Refused,
                 "exit 2: .*--values needs the MODELs", id="cli-compare-values-without-models"),
    pytest.param(lambda: _cli("compare", "absorber", "absorber", "--out", _folder() / "new"), Refused,
                 "exit 2: .*a model is named twice", id="cli-compare-model-twice"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("missing_k.json")), ValueError,
                 r"entry 'my_car.py': conventional: missing parameter or weight 'k'", id="values-missing-parameter"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("extra.json")), ValueError,
                 r"entry 'my_car.py': conventional: unknown parameter or weight 'zeta'", id="values-unknown-parameter"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("text_value.json")), ValueError,
                 r"'my_car.py': 'ms' must be a finite number; got 'heavy'", id="values-text"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("nan.json")), ValueError,
                 r"nan.json: not valid JSON \(NaN is not JSON", id="values-nan"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("broken.json")), ValueError,
                 "broken.json: not valid JSON", id="values-broken-json"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("not_object.json")), ValueError,
                 r"expected a JSON object .*got list", id="values-not-an-object"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("entry_list.json")), ValueError,
                 r"the entry of 'my_car.py' must be an object .*got list", id="values-entry-not-an-object"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("typo.json")), ValueError,
                 r"'absorbr' names no model given", id="values-entry-for-no-model"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _u("twice.json")), ValueError,
                 r"'my_car.py', 'conventional' all name the model", id="values-two-entries-one-model"),
    pytest.param(lambda: _resolve([str(_u("my_car.py"))], _user_files()), ValueError,
                 "is a folder, not a JSON file", id="values-folder"),
    pytest.param(lambda: _cli("plot", "series_inerter", "--out", _folder() / "new"), Refused,
                 r"exit 2: avabsorber plot: model 'series_inerter' is not a model of the equal-terms comparison .*--values",
                 id="cli-plot-shipped-model-outside-comparison"),
    pytest.param(lambda: _cli("plot", "absorber", "--outputs", "sprung_acceleration,wheel_speed", "--out",
                              _folder() / "new"), Refused,
                 r"exit 2: avabsorber plot: --outputs: absorber has no output 'wheel_speed'; its outputs are",
                 id="cli-plot-unknown-output"),
    pytest.param(lambda: _cli("plot", "absorber", "--outputs", "actuator_force", "--out", _folder() / "new"),
                 Refused, r"exit 2: .*'actuator_force' is zero in the passive design \(u = 0\); add --control lqr",
                 id="cli-plot-zero-output-passive"),
    pytest.param(lambda: _cli("plot", "conventional", "--control", "lqr", "--out", _folder() / "new"), Refused,
                 r"exit 2: .*--control lqr: conventional has no actuator", id="cli-plot-active-without-actuator"),
    pytest.param(lambda: _cli("plot", "absorber", "--road", "Z", "--out", _folder() / "new"), Refused,
                 r"exit 2: usage: (.|\n)*--road: invalid choice: 'Z'", id="cli-plot-road-class"),
    pytest.param(lambda: _cli("plot", "absorber", "--speed", "-3", "--out", _folder() / "new"), Refused,
                 r"exit 2: usage: (.|\n)*--speed: must be a positive speed in m/s; got '-3'", id="cli-plot-speed"),
    pytest.param(lambda: _cli("plot", "absorber", "--outputs", "a,,b", "--out", _folder() / "new"), Refused,
                 r"exit 2: usage: (.|\n)*--outputs: must be output names separated by commas", id="cli-plot-outputs-empty"),
    pytest.param(lambda: _cli("plot", "absorber", "--road", "H", "--intensity", "paper", "--out", _folder() / "new"),
                 Refused, r"exit 1: avabsorber plot: road_class must be one of A, B, C, D, E, F, G",
                 id="cli-plot-paper-road-class-h"),
    pytest.param(lambda: _response(outputs=["tyre_deflection", "tyre_deflection"]), ValueError,
                 "names an output twice", id="plot-output-twice"),
    pytest.param(lambda: _response(outputs=[]), ValueError, "must name at least one output", id="plot-outputs-empty"),
    pytest.param(lambda: _response(intensity="measured"), ValueError, "intensity must be one of iso, paper",
                 id="plot-intensity"),
    pytest.param(lambda: _compare_models_unknown(), ValueError, "'series_inerter' not in the comparison",
                 id="compare-layouts-model-outside"),
]


def _compare_models_unknown():
    from avabsorber.apps.compare import compare_layouts

    return compare_layouts(models=("series_inerter",))


# --- the Pareto front and nondominated points


def _pareto(**kwargs):
    from helpers import paper_absorber

    from avabsorber.apps.pareto import pareto_front

    return pareto_front("absorber", **({"W": 1.0} | kwargs), **paper_absorber())


def _nondominated(points):
    from avabsorber.apps.pareto import nondominated

    return nondominated(points)


CASES += [
    # numpy's "could not convert string to float: 'abc'"
    pytest.param(lambda: _pareto(weights="abc"), ValueError, r"weights must be nonnegative and finite, of shape \(M, 3\)",
                 id="pareto-weights-str"),
    # a str was read as its characters: "absorber: no output 's'"
    pytest.param(lambda: _pareto(outputs="sprung_acceleration"), TypeError,
                 r"outputs must be a sequence of at least two output names of absorber; got str", id="pareto-outputs-str"),
    # the docstring promised an IntensityMatrix; optimise's "W must be a finite real number" came after the
    # reference designs were built
    pytest.param(lambda: _pareto(W=None), TypeError, r"pareto_front: W \(road-velocity intensity, m\^2/s\) is required",
                 id="pareto-W-none"),
    # a NaN row was "on the front"; a 1-D array raised numpy's IndexError
    pytest.param(lambda: _nondominated(np.array([[1.0, 2.0], [np.nan, 1.0]])), ValueError,
                 r"points must be a finite array of shape \(M, k\); got NaN or inf in row 1", id="nondominated-nan"),
    pytest.param(lambda: _nondominated(np.array([1.0, 2.0])), ValueError,
                 r"points must be a finite array of shape \(M, k\); got shape \(2,\)", id="nondominated-1d"),
]
