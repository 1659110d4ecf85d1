"""Progress bars of long work: forced on they count the right total on the stream, automatic ones stay
silent where standard error is not interactive, and no result depends on them."""

import io
import re

import numpy as np
import pytest

import avabsorber as av
from avabsorber.apps.pareto import pareto_front
from avabsorber.numerics import _progress as progress_module
from avabsorber.numerics._progress import _default_progress, _progress, _steps
from avabsorber.vehicle.roads import profiles
from conftest import call_main
from helpers import TABLE_1, WEIGHTS_ACTIVE, WEIGHTS_PASSIVE, paper_absorber

XI = np.linspace(0.1, 1.2, 12)
C = av.damping_from_ratio(XI, TABLE_1["ms"], TABLE_1["k"])


class _Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def _final(text: str) -> str:
    """The bar's last state (tqdm redraws it after carriage returns)."""
    return [part for part in re.split(r"[\r\n]", text) if part.strip()][-1]


def _calls():
    seen = []
    return seen, lambda done, total: seen.append((done, total))


def _monotone_to_total(seen):
    done = [d for d, _ in seen]
    return done == sorted(done) and seen[-1][0] == seen[-1][1]


def test_a_forced_bar_writes_its_count_and_total_to_the_stream():
    stream = io.StringIO()
    with _progress(True, 7, "work", "chunk", stream=stream) as bar:
        for _ in range(7):
            bar.advance()
    last = _final(stream.getvalue())
    assert last.startswith("work:") and "7/7" in last and "chunk" in last


def test_an_automatic_bar_is_silent_on_a_stream_that_is_not_a_terminal(monkeypatch):
    monkeypatch.setattr(progress_module, "_DELAY", 0.0)  # silent because of the stream, not the delay
    quiet, terminal = io.StringIO(), _Terminal()
    for stream in (quiet, terminal):
        with _progress(None, 3, "work", stream=stream) as bar:
            bar.advance(3)
    assert quiet.getvalue() == ""
    assert "3/3" in _final(terminal.getvalue())


def test_a_jupyter_kernels_standard_error_counts_as_interactive(monkeypatch):
    """A notebook shows a kernel's standard error live, though it is no terminal (checked in a real kernel
    too: the sweep's bar arrives as its stderr output)."""
    import sys
    import types

    class ZMQInteractiveShell:
        pass

    stream = io.StringIO()
    monkeypatch.setattr(sys, "stderr", stream)
    assert not progress_module._interactive(stream)
    monkeypatch.setitem(sys.modules, "IPython", types.SimpleNamespace(get_ipython=ZMQInteractiveShell))
    monkeypatch.setitem(sys.modules, "ipykernel", types.ModuleType("ipykernel"))
    assert progress_module._interactive(stream)
    assert not progress_module._interactive(io.StringIO())  # another stream than the kernel's stderr


def test_automatic_bars_inside_a_drawing_bar_stay_silent_and_false_draws_nothing(monkeypatch):
    monkeypatch.setattr(progress_module, "_DELAY", 0.0)
    outer, inner, off = io.StringIO(), _Terminal(), _Terminal()
    with _progress(True, 1, "outer", stream=outer) as bar:
        with _progress(None, 2, "inner", stream=inner) as nested:
            nested.advance(2)
        bar.advance()
    with _progress(False, 2, "off", stream=off) as bar:
        bar.advance(2)
    assert inner.getvalue() == "" and off.getvalue() == ""
    with _progress(None, 2, "after", stream=inner) as bar:  # the outer bar closed: automatic bars show again
        bar.advance(2)
    assert "2/2" in _final(inner.getvalue())


def test_the_command_line_default_decides_what_automatic_means(monkeypatch):
    monkeypatch.setattr(progress_module, "_DELAY", 0.0)
    on, off = io.StringIO(), _Terminal()
    with _default_progress(True), _progress(None, 2, "on", stream=on) as bar:
        bar.advance(2)
    with _default_progress(False), _progress(None, 2, "off", stream=off) as bar:
        bar.advance(2)
    assert "2/2" in _final(on.getvalue()) and off.getvalue() == ""
    with pytest.raises(TypeError, match=r"progress must be True, False or None; got str"):
        with _default_progress("yes"):
            pass


def test_steps_are_told_by_message_to_a_callable_or_counted_on_a_bar():
    messages = []
    bar = _steps(messages.append, "reproduce")
    bar.step("first")
    bar.step("second")
    bar.close()
    assert messages == ["first", "second"]
    stream = io.StringIO()
    with _progress(True, None, "reproduce", "step", stream=stream) as bar:
        bar.step("first")
        bar.step("second")
    assert "2step" in _final(stream.getvalue()).replace(" ", "")


def test_sweep_reports_its_chunks_and_its_result_does_not_depend_on_the_bar(capsys):
    values = dict(**paper_absorber(C), **WEIGHTS_ACTIVE)
    plain = av.sweep("absorber", control="lqr", W=1.0, chunk_size=5, progress=False, **values)
    assert capsys.readouterr().err == ""
    shown = av.sweep("absorber", control="lqr", W=1.0, chunk_size=5, progress=True, **values)
    last = _final(capsys.readouterr().err)
    assert last.startswith("sweep:") and "3/3" in last  # 12 points in chunks of 5
    quiet = av.sweep("absorber", control="lqr", W=1.0, chunk_size=5, **values)  # pytest's stderr is no terminal
    assert capsys.readouterr().err == ""
    for other in (shown, quiet):
        assert np.array_equal(other.J, plain.J)
        assert all(np.array_equal(other.rms[o], plain.rms[o]) for o in plain.rms)


def test_optimise_reports_the_starts_that_stopped(capsys):
    args = ("absorber", ["kd", "cd"], None, "J")
    values = dict(**paper_absorber(), **WEIGHTS_PASSIVE)
    plain = av.optimise(*args, starts=4, progress=False, **values)
    seen, report = _calls()
    counted = av.optimise(*args, starts=4, progress=report, **values)
    assert _monotone_to_total(seen) and seen[-1] == (4, 4)
    shown = av.optimise(*args, starts=4, progress=True, **values)
    assert "4/4" in _final(capsys.readouterr().err)
    for other in (counted, shown):
        np.testing.assert_array_equal(other.x, plain.x)
        np.testing.assert_array_equal(other.fun, plain.fun)
        assert other.messages == plain.messages and other.evaluations == plain.evaluations


def test_constrained_optimise_and_groups_of_starts_report_every_start():
    values = dict(**paper_absorber(), **WEIGHTS_PASSIVE)
    seen, report = _calls()
    result = av.optimise("absorber", ["kd"], None, "J", starts=np.array([[values["kd"]], [0.7 * values["kd"]]]),
                         chunk_size=1, progress=report, constraints=["rms:absorber_stroke<=0.03"],
                         W=av.road_intensity(("iso", "C"), 25.0), **values)
    assert seen == [(1, 2), (2, 2)]
    assert result.feasible.all() and len(result.active_constraints) == 2


def test_groups_of_starts_are_the_starts_of_one_draw_run_group_by_group():
    """chunk_size splits the drawn starts: each group is the optimisation of those starts alone."""
    args = ("absorber", ["kd", "cd"], None, "J")
    values = dict(**paper_absorber(), **WEIGHTS_PASSIVE)
    grouped = av.optimise(*args, starts=3, chunk_size=2, **values)
    whole = av.optimise(*args, starts=3, **values)
    np.testing.assert_array_equal(grouped.x0, whole.x0)
    for s0 in (0, 2):
        alone = av.optimise(*args, starts=grouped.x0[s0:s0 + 2], **values)
        np.testing.assert_array_equal(grouped.x[s0:s0 + 2], alone.x)
        assert grouped.messages[s0:s0 + 2] == alone.messages
    assert grouped.evaluations > max(whole.evaluations, 1)
    np.testing.assert_allclose(grouped.fun, whole.fun, rtol=1e-9)  # the same optima, to rounding


def test_road_simulations_report_their_steps_and_their_outputs_do_not_depend_on_the_bar(capsys):
    loop = av.design("absorber", "lqr", **paper_absorber(), **WEIGHTS_ACTIVE)
    plain = av.simulate_road(loop, 1e-3, 1e-3, 500, realisations=3, rng=4, progress=False)
    shown = av.simulate_road(loop, 1e-3, 1e-3, 500, realisations=3, rng=4, progress=True)
    last = _final(capsys.readouterr().err)
    assert last.startswith("simulate:") and "500/500" in last
    for name, y in plain.outputs.items():
        assert np.array_equal(shown.outputs[name], y)


def test_the_nonlinear_simulation_reports_the_samples_every_member_reached():
    loop = av.design("absorber", "passive", **paper_absorber())
    road = profiles.bump(0.05, 0.5, 10.0, 2e-3, 0.2, start=0.05)
    seen, report = _calls()
    counted = loop.simulate_nonlinear(road, progress=report)
    plain = loop.simulate_nonlinear(road, progress=False)
    T = road.t.shape[0]
    assert _monotone_to_total(seen) and seen[-1] == (T, T) and len(seen) > 2
    assert np.array_equal(counted.state, plain.state)


def test_a_pareto_front_reports_its_points():
    from avabsorber.apps.paper import data as paper

    p = paper.reference_parameters()
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    seen, report = _calls()
    weights = np.array([[0.6, 0.2, 0.2], [0.2, 0.2, 0.6]])
    counted = pareto_front("absorber", weights=weights, W=2.0, progress=report, **values)
    plain = pareto_front("absorber", weights=weights, W=2.0, progress=False, **values)
    assert seen == [(1, 2), (2, 2)]
    assert np.array_equal(counted.rms, plain.rms) and np.array_equal(counted.parameters, plain.parameters)


def test_the_command_line_draws_a_bar_only_when_asked_or_at_a_terminal():
    args = ("optimise", "absorber", "--vary", "kd", "cd", "--starts", "3")
    code, out, err = call_main(*args, "--progress")
    assert code == 0 and "optimise:" in err and "3/3" in _final(err)
    code, quiet_out, quiet_err = call_main(*args)  # standard error is a StringIO here: no terminal
    assert code == 0 and quiet_err == "" and quiet_out == out
    code, _, off_err = call_main(*args, "--no-progress")
    assert code == 0 and off_err == ""


@pytest.mark.parametrize("call", [
    lambda: av.optimise("absorber", ["kd"], None, "J", progress="yes", **paper_absorber(), **WEIGHTS_PASSIVE),
    lambda: av.simulate_road(av.design("absorber", "passive", **paper_absorber()), 1e-3, 1e-3, 10, progress=2.5),
    lambda: pareto_front("absorber", W=1.0, progress=[1], **paper_absorber()),
])
def test_a_progress_that_is_no_flag_nor_callable_is_refused_by_name(call):
    with pytest.raises(TypeError, match=r"progress must be True, False, None or a callable\(done, total\); got"):
        call()
