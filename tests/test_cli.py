"""The command line: version, exit statuses, one-line failures, nothing half-written.

The commands run in-process (``main([...])``); their computations are
replaced by stand-ins that either return the session's reproduction or fail
the test if called, so that "fails before computing" is checked, not timed.
"""

import json
import os
import stat
import sys
from importlib.metadata import version

import pytest

import avabsorber
from avabsorber.apps import cli
from avabsorber.apps.compare import OUTPUT_FILES
from avabsorber.apps.figures import FIGURES
from avabsorber.apps.paper import reproduce as reproduce_module
from conftest import call_main

# One worker computes the session's reproduction for both files (pytest-xdist --dist loadgroup).
pytestmark = pytest.mark.xdist_group("reproduction")

REPRODUCE_FILES = (*FIGURES, "report.md", "report.json")
FILES = {"reproduce": REPRODUCE_FILES, "compare": OUTPUT_FILES}


def _never(*args, **kwargs):
    raise AssertionError("the computation ran although the output folder was refused")


@pytest.fixture
def no_computation(monkeypatch):
    """Both commands' computations fail the test if called."""
    import avabsorber.apps.compare as compare

    monkeypatch.setattr(reproduce_module, "reproduce", _never)
    monkeypatch.setattr(compare, "compare_layouts", _never)


@pytest.fixture
def quick(monkeypatch, reproduction):
    """reproduce returns the session's result and the figures are stand-ins: writing takes milliseconds."""
    import avabsorber.apps.figures as figures

    def fake_figures(result, out):
        paths = [out / name for name in FIGURES]
        for path in paths:
            path.write_bytes(b"\x89PNG stand-in")
        return paths

    monkeypatch.setattr(reproduce_module, "reproduce", lambda progress=None: reproduction)
    monkeypatch.setattr(figures, "write_figures", fake_figures)


def assert_one_line(err, *fragments):
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_version_comes_from_the_package_metadata(capsys):
    assert cli.main(["--version"]) == cli.EXIT_OK
    assert capsys.readouterr().out.strip() == f"avabsorber {avabsorber.__version__}"
    assert avabsorber.__version__ == version("avabsorber")


def test_usage_errors_exit_2(capsys):
    assert cli.main([]) == cli.EXIT_USAGE
    assert cli.main(["no-such-command"]) == cli.EXIT_USAGE
    assert cli.main(["reproduce", "--no-such-option"]) == cli.EXIT_USAGE
    assert "usage: avabsorber" in capsys.readouterr().err


def test_help_lists_the_exit_statuses(capsys):
    assert cli.main(["--help"]) == cli.EXIT_OK
    assert "130 interrupted" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_out_onto_a_file_fails_before_computing(command, tmp_path, no_computation):
    target = tmp_path / "a_file"
    target.write_text("mine")
    code, _, err = call_main(command, "--out", target)
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, f"avabsorber {command}", "is a file, not a folder")
    assert target.read_text() == "mine"


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_out_below_a_file_fails_before_computing(command, tmp_path, no_computation):
    (tmp_path / "a_file").write_text("mine")
    code, _, err = call_main(command, "--out", tmp_path / "a_file" / "results")
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "which is a file, not a folder")


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_out_without_write_permission_fails_before_computing(command, tmp_path, no_computation, monkeypatch):
    """The permission check, with os.access saying no (tests run as root, who may write anywhere)."""
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode, **kw: False if mode & os.W_OK else real_access(path, mode))
    code, _, err = call_main(command, "--out", tmp_path / "results")
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "no permission to write into")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root may write into read-only folders")
def test_out_into_a_read_only_folder_fails_before_computing(tmp_path, no_computation):
    folder = tmp_path / "read_only"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        code, _, err = call_main("reproduce", "--out", folder / "results")
    finally:
        folder.chmod(stat.S_IRWXU)
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "permission")


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_a_folder_named_like_a_result_fails_before_computing(command, tmp_path, no_computation):
    name = FILES[command][-1]
    (tmp_path / name).mkdir()
    code, _, err = call_main(command, "--out", tmp_path, "--force")
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "holds folders named like the results", name)


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_results_are_not_overwritten_without_force(command, tmp_path, no_computation):
    name = FILES[command][-1]
    (tmp_path / name).write_text("{}")
    code, _, err = call_main(command, "--out", tmp_path)
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "already holds", name, "--force")
    assert (tmp_path / name).read_text() == "{}"


def test_force_overwrites_and_keeps_the_users_other_files(tmp_path, quick):
    (tmp_path / "report.json").write_text("{}")
    (tmp_path / "notes.txt").write_text("mine")
    code, out, err = call_main("reproduce", "--out", tmp_path, "--force")
    assert code == cli.EXIT_OK, err
    assert json.loads((tmp_path / "report.json").read_text())["claims"]["C1"]["status"] == "reproduced"
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*REPRODUCE_FILES, "notes.txt"])


def test_a_new_results_folder_has_ordinary_permissions(tmp_path, quick):
    out = tmp_path / "deep" / "results"
    assert call_main("reproduce", "--out", out)[0] == cli.EXIT_OK
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~umask
    assert sorted(p.name for p in out.iterdir()) == sorted(REPRODUCE_FILES)


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_ctrl_c_leaves_no_results_folder_and_the_next_run_succeeds(tmp_path, quick, monkeypatch):
    import avabsorber.apps.paper.report as report

    out = tmp_path / "results"
    real_write_report = report.write_report
    monkeypatch.setattr(report, "write_report", _interrupt)  # after the figures were written
    code, _, err = call_main("reproduce", "--out", out)
    assert code == cli.EXIT_INTERRUPTED
    assert_one_line(err, "avabsorber reproduce: interrupted")
    assert list(tmp_path.iterdir()) == []  # neither the folder nor a staging folder
    monkeypatch.setattr(report, "write_report", real_write_report)
    code, _, err = call_main("reproduce", "--out", out)
    assert code == cli.EXIT_OK, err
    assert sorted(p.name for p in out.iterdir()) == sorted(REPRODUCE_FILES)


def test_ctrl_c_with_force_leaves_the_previous_results_as_they_were(tmp_path, quick, monkeypatch):
    import avabsorber.apps.paper.report as report

    assert call_main("reproduce", "--out", tmp_path)[0] == cli.EXIT_OK
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    monkeypatch.setattr(report, "write_report", _interrupt)
    assert call_main("reproduce", "--out", tmp_path, "--force")[0] == cli.EXIT_INTERRUPTED
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_ctrl_c_during_compare(tmp_path, monkeypatch):
    import avabsorber.apps.compare as compare

    monkeypatch.setattr(compare, "compare_layouts", _interrupt)
    code, _, err = call_main("compare", "--out", tmp_path / "cmp")
    assert code == cli.EXIT_INTERRUPTED
    assert_one_line(err, "avabsorber compare: interrupted")
    assert list(tmp_path.iterdir()) == []


def test_an_os_error_while_writing_is_one_line(tmp_path, quick, monkeypatch):
    import avabsorber.apps.paper.report as report

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device", str(tmp_path / "report.json"))

    monkeypatch.setattr(report, "write_report", disk_full)
    code, _, err = call_main("reproduce", "--out", tmp_path / "results")
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, "avabsorber reproduce: No space left on device", "report.json")
    assert list(tmp_path.iterdir()) == []


def test_the_command_line_module_is_cheap_to_import():
    """Only argparse (and what avabsorber itself loads) at import: no application, no matplotlib."""
    import subprocess
    import sys

    code = ("import sys, avabsorber.apps.cli; "
            "bad = [m for m in ('matplotlib', 'scipy.optimize', 'avabsorber.apps.paper', 'avabsorber.apps.compare') "
            "if m in sys.modules]; print(bad)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stdout + res.stderr


@pytest.mark.parametrize("command", ["reproduce", "compare"])
def test_out_as_a_broken_symlink_fails_before_computing(command, tmp_path, no_computation):
    """It used to be accepted, then the final rename failed after the whole computation ("Not a directory")."""
    link = tmp_path / "results"
    link.symlink_to(tmp_path / "gone")
    code, _, err = call_main(command, "--out", link)
    assert code == cli.EXIT_FAILURE
    assert_one_line(err, f"avabsorber {command}", "is a symbolic link to", "which does not exist")
    assert link.is_symlink() and sorted(os.listdir(tmp_path)) == ["results"]


def test_an_empty_out_is_a_usage_error_not_the_current_folder(tmp_path, no_computation, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["compare", "--out", ""]) == cli.EXIT_USAGE
    assert "--out: must name a folder" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []


def test_out_through_a_symlink_to_a_folder_writes_into_that_folder(tmp_path, quick):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    code, _, err = call_main("reproduce", "--out", tmp_path / "link")
    assert code == cli.EXIT_OK, err
    assert sorted(os.listdir(real)) == sorted(REPRODUCE_FILES)
    assert (tmp_path / "link").is_symlink()


def test_strict_json_writes_null_for_every_non_finite_number_and_plain_numbers_for_numpy():
    import numpy as np

    from avabsorber.apps.strict_json import dumps

    text = dumps({"a": float("nan"), "b": [np.inf, -np.inf, np.float64(2.5)], "c": np.array([1.0, np.nan]),
                  "d": np.int64(3), "e": (np.bool_(True), None, "x")})

    def refuse(constant):
        raise ValueError(constant)

    assert json.loads(text, parse_constant=refuse) == {"a": None, "b": [None, None, 2.5], "c": [1.0, None], "d": 3,
                                                       "e": [True, None, "x"]}


@pytest.mark.parametrize("command", ["compare", "plot"])
def test_help_says_where_a_user_models_values_come_from(command, capsys):
    assert cli.main([command, "--help"]) == cli.EXIT_OK
    text = " ".join(capsys.readouterr().out.split())
    assert "--values FILE.json" in text and '{"my_car.py": {"ms": 400' in text
    assert "every parameter and weight of its model" in text
    from avabsorber.apps.compare import compared_models

    listed = text[text.index("A model of the equal-terms comparison"):text.index("without an entry takes")]
    assert all(name in listed for name in compared_models())  # the help's list is the comparison's


def test_ctrl_c_during_plot_leaves_no_results_folder(tmp_path, monkeypatch):
    import avabsorber.apps.figures as figures

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(figures, "write_model_figure", interrupted)
    code, _, err = call_main("plot", "conventional", "--out", tmp_path / "new")
    assert code == cli.EXIT_INTERRUPTED and "is as it was" in err
    assert not (tmp_path / "new").exists() and list(tmp_path.iterdir()) == []


_HOLD_RESULTS = """
import pathlib, sys
from avabsorber.apps.results import results_folder

with results_folder(pathlib.Path(sys.argv[1]), ["report.json"]) as staging:
    (staging / "report.json").write_text("first run")
    print("writing", flush=True)
    sys.stdin.readline()
"""


def _holder(out):
    """A second process inside results_folder(out), until told to finish (a line on its stdin)."""
    import subprocess

    holder = subprocess.Popen([sys.executable, "-c", _HOLD_RESULTS, str(out)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "writing"
    return holder


def test_a_second_run_into_a_folder_being_written_is_refused_at_once(tmp_path):
    from avabsorber.apps.results import LOCK_NAME

    out = tmp_path / "results"
    holder = _holder(out)
    try:
        code, stdout, stderr = call_main("reproduce", "--out", out)  # this process is the second run
        assert code == 1, stderr
        assert (f"avabsorber reproduce: --out {out} is being written by another avabsorber run (process "
                f"{holder.pid}, which holds {out / LOCK_NAME}); wait for it to finish or give another --out"
                in stderr), stderr
        assert stdout == ""  # refused before computing anything
    finally:
        holder.communicate("\n", timeout=60)
    assert holder.returncode == 0
    assert (out / "report.json").read_text() == "first run"
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]  # no lock, no staging left


def test_a_run_killed_while_writing_leaves_no_lock_behind(tmp_path):
    import signal

    from avabsorber.apps.results import ResultsBusyError, results_folder

    out = tmp_path / "results"
    holder = _holder(out)
    with pytest.raises(ResultsBusyError, match=f"process {holder.pid}"):
        with results_folder(out, ["report.json"]):
            pass
    holder.send_signal(signal.SIGKILL)
    holder.wait(timeout=60)
    with results_folder(out, ["report.json"], force=True) as staging:
        (staging / "report.json").write_text("second run")
    assert (out / "report.json").read_text() == "second run"


def test_a_failed_run_leaves_no_folder_it_created(tmp_path):
    from avabsorber.apps.results import results_folder

    out = tmp_path / "new" / "results"
    with pytest.raises(RuntimeError, match="computation failed"):
        with results_folder(out, ["report.json"]):
            raise RuntimeError("computation failed")
    assert not out.exists()
    with results_folder(out, ["report.json"]) as staging:  # nor a lock that blocks the next run
        (staging / "report.json").write_text("x")
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
