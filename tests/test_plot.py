"""``avabsorber plot``: the PNG exists and is an image; the curves drawn are the model's frequency response."""

import json
import shutil

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov

import avabsorber as av
from avabsorber.apps.plot import FREQUENCIES_HZ, model_response
from conftest import call_main

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ABSORBER = {"ms": 454.5, "mn": 45.45, "md": 22.725, "k": 27625.0, "c": 2300.0, "kp": 221000.0, "kd": 1252.8,
            "cd": 42.9, "rho1": 5e4, "rho2": 5e3, "rho3": 1e-5}


@pytest.fixture
def drawn(monkeypatch):
    """The figures saved while the test runs (their lines are what the PNG shows)."""
    from matplotlib.figure import Figure

    figures, save = [], Figure.savefig

    def spy(self, *args, **kwargs):
        figures.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", spy)
    return figures


def _image(path):
    import matplotlib.image

    assert path.read_bytes()[:8] == PNG_SIGNATURE
    pixels = matplotlib.image.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 300 and pixels.shape[1] > 300
    assert pixels.std() > 0.05  # not a blank canvas
    return pixels


def _curves(figure):
    """(left |H| ydata, right PSD ydata, x) of every row of the plot's figure."""
    axes = figure.axes
    return [(axes[2 * i].lines[0].get_ydata(), axes[2 * i + 1].lines[0].get_ydata(), axes[2 * i].lines[0].get_xdata())
            for i in range(len(axes) // 2)]


def test_plot_lqr_draws_the_frequency_response_and_psd_of_the_lqr_design(tmp_path, drawn):
    values = tmp_path / "values.json"
    values.write_text(json.dumps({"absorber": ABSORBER}))
    out = tmp_path / "out"
    code, stdout, stderr = call_main("plot", "absorber", "--values", values, "--control", "lqr", "--outputs",
                                     "sprung_acceleration,actuator_force", "--road", "b", "--speed", "20",
                                     "--out", out)
    assert code == 0, stderr
    _image(out / "plot_absorber_lqr.png")
    cl = av.design("absorber", "lqr", **ABSORBER)
    H = av.frequency_response(cl.A, cl.B1, cl.C, omega=2 * np.pi * FREQUENCIES_HZ)[..., 0]
    W = float(av.road.iso_intensity("B", 20.0))
    (acc, acc_psd, f), (force, force_psd, _) = _curves(drawn[-1])
    np.testing.assert_array_equal(f, FREQUENCIES_HZ)
    m = av.load_model("absorber")
    for drawn_H, drawn_psd, output in ((acc, acc_psd, "sprung_acceleration"), (force, force_psd, "actuator_force")):
        h = np.abs(H[:, m.output_index(output)])
        np.testing.assert_allclose(drawn_H, h, rtol=1e-12)
        np.testing.assert_allclose(drawn_psd, 2 * W * h ** 2, rtol=1e-12)
    assert f"{float(cl.rms(W=W)['actuator_force']):.4g} N" in stdout


def test_plot_of_a_user_model_file_takes_its_values_from_the_file(tmp_path, drawn):
    car = tmp_path / "my_car.py"
    shutil.copy(av.load_model("conventional").module.__file__, car)
    mine = {"ms": 400.0, "mn": 40.0, "k": 25000.0, "c": 2500.0, "kp": 200000.0, "rho1": 5e4, "rho2": 5e3}
    values = tmp_path / "values.json"
    values.write_text(json.dumps({"my_car.py": mine, "absorber": ABSORBER}))  # plot takes its own entry
    code, _, stderr = call_main("plot", car, "--values", values, "--outputs", "tyre_deflection,sprung_acceleration",
                                "--out", tmp_path / "out")
    assert code == 0, stderr
    _image(tmp_path / "out" / "plot_conventional_passive.png")
    cl = av.passive_design(car, **mine)
    H = av.frequency_response(cl.A, cl.B1, cl.C, omega=2 * np.pi * FREQUENCIES_HZ)[..., 0]
    curves = _curves(drawn[-1])
    assert len(curves) == 2  # in the order asked for
    for (drawn_H, _, _), row in zip(curves, (2, 0)):
        np.testing.assert_allclose(drawn_H, np.abs(H[:, row]), rtol=1e-12)


def test_plot_of_a_shipped_model_without_values_uses_its_design_of_the_comparison(tmp_path, drawn):
    from avabsorber.apps.compare import compare_layouts

    code, _, stderr = call_main("plot", "wheel_absorber", "--outputs", "absorber_stroke", "--out", tmp_path)
    assert code == 0, stderr
    _image(tmp_path / "plot_wheel_absorber_passive.png")
    passive = next(r for r in compare_layouts(models=("wheel_absorber",)) if not r.active)
    cl = av.passive_design("wheel_absorber", **passive.values)
    H = av.frequency_response(cl.A, cl.B1, cl.C, omega=2 * np.pi * FREQUENCIES_HZ)[..., 0]
    m = av.load_model("wheel_absorber")
    (drawn_H, _, _), = _curves(drawn[-1])
    np.testing.assert_allclose(drawn_H, np.abs(H[:, m.output_index("absorber_stroke")]), rtol=1e-12)


def test_by_default_every_output_but_those_zero_in_the_design_is_drawn():
    m = av.load_model("absorber")
    passive = model_response(m, ABSORBER)
    assert passive.outputs == tuple(o for o in m.outputs if o != "actuator_force")  # u = 0
    assert model_response(m, ABSORBER, control="lqr").outputs == m.outputs
    with pytest.warns(DeprecationWarning, match="control="):
        assert model_response(m, ABSORBER, active=True).control == "lqr"


def test_the_psd_integrates_to_the_variance_by_scipys_lyapunov_solver():
    """One-sided per Hz: int_0^inf 2 W |H|^2 df = C X C^T with A X + X A^T + W B1 B1^T = 0."""
    m = av.load_model("absorber")
    f = np.logspace(-5, 5, 40001)
    r = model_response(m, ABSORBER, road_class="D", speed=12.0, intensity="paper", f=f)
    W = float(av.road.paper_intensity("D", 12.0))
    params, _ = m.split_values(ABSORBER)
    A, B1, _ = (np.asarray(x) for x in m.state_space(**params))
    C, _ = (np.asarray(x) for x in m.output_matrices(**params))
    X = solve_continuous_lyapunov(A, -W * B1 @ B1.T)
    for output in ("sprung_acceleration", "tyre_deflection", "absorber_stroke"):
        c = C[m.output_index(output)]
        variance = np.trapezoid(r.psd[output] * f, np.log(f))  # df = f dlog f, accurate on a log grid
        assert variance == pytest.approx(float(c @ X @ c), rel=1e-4), output
        assert r.rms[output] ** 2 == pytest.approx(float(c @ X @ c), rel=1e-9), output


def test_plot_refuses_to_overwrite_without_force_and_leaves_the_file(tmp_path):
    target = tmp_path / "plot_conventional_passive.png"
    target.write_bytes(b"mine")
    code, _, stderr = call_main("plot", "conventional", "--out", tmp_path)
    assert code == 1 and "already holds plot_conventional_passive.png; use --force" in stderr
    assert target.read_bytes() == b"mine"


def test_plot_active_is_the_deprecated_spelling_of_control_lqr(tmp_path, drawn):
    values = tmp_path / "values.json"
    values.write_text(json.dumps({"absorber": ABSORBER}))
    code, _, stderr = call_main("plot", "absorber", "--values", values, "--active", "--outputs", "sprung_acceleration",
                                "--out", tmp_path / "out")
    assert code == 0 and "--active is deprecated; use --control lqr" in stderr
    assert (tmp_path / "out" / "plot_absorber_lqr.png").exists()
    code, _, stderr = call_main("plot", "absorber", "--values", values, "--active", "--control", "shaped",
                                "--out", tmp_path / "other")
    assert code == 2 and "not both" in stderr
