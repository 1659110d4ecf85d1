"""``avabsorber simulate``: the files it writes hold the library's nonlinear run, and bad requests exit 2."""

import csv

import numpy as np
import pytest

import avabsorber as av
from avabsorber.apps import cli
from avabsorber.apps.compare import design_values
from avabsorber.apps.simulate import profile_road, simulation_file_names
from conftest import call_main

ARGS = ("--duration", "0.4", "--dt", "0.0015", "--speed", "10")


@pytest.fixture(scope="module")
def pothole_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("simulate")
    code, stdout, stderr = call_main("simulate", "absorber", "--profile", "pothole", "--control", "lqr",
                                     "--set", "u_max=400", *ARGS, "--out", out)
    return out, code, stdout, stderr


def test_simulate_writes_the_library_run_as_csv_and_a_figure(pothole_run):
    out, code, stdout, stderr = pothole_run
    assert code == cli.EXIT_OK, stderr
    png, samples, events = (out / name for name in simulation_file_names("absorber", "lqr", "pothole"))
    assert png.read_bytes()[:4] == b"\x89PNG"
    with open(samples) as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    road = profile_road("pothole", 10.0, 0.0015, 0.4)
    loop = av.design("absorber", "lqr", **design_values("absorber", True))
    run = loop.simulate_nonlinear(road, values={"u_max": 400.0})
    assert np.allclose(data[:, header.index("t [s]")], road.t)
    for name in run.outputs:
        y = run.outputs[name]
        assert np.allclose(data[:, header.index(name)], y, rtol=1e-8, atol=1e-8 * np.abs(y).max()), name
    force = data[:, header.index("u force [N]")]
    assert np.max(np.abs(force)) <= 400.0 * (1 + 1e-8)
    with open(events) as f:
        logged = list(csv.reader(f))[1:]
    assert len(logged) == sum(len(times) for _, times, _ in run.events.values())
    assert f"{float(run.measures()['lift_offs_kp']):.5g}" in stdout


@pytest.mark.parametrize("args, fragment", [
    (("--set", "gap_bumpp=0.1"), "'gap_bumpp' not a parameter"),
    (("--set", "k=1", "--set", "k=2"), "names a value twice"),
    (("--profile", "cobbles"), "invalid choice"),
    (("--sensor", "sprung_acceleration=1e-4"), "--sensor is for --control lqg"),
])
def test_bad_simulate_requests_exit_2(tmp_path, args, fragment):
    code, _, err = call_main("simulate", "absorber", *args, *ARGS, "--out", tmp_path / "out")
    assert code == cli.EXIT_USAGE and fragment in err, err


def test_simulate_drives_a_half_car_rear_contact_the_wheelbase_later(tmp_path):
    from avabsorber.vehicle import cars

    code, stdout, stderr = call_main("simulate", "half_car_absorbers", "--profile", "pothole", "--duration", "0.8",
                                     "--dt", "0.0015", "--speed", "10", "--out", tmp_path)
    assert code == cli.EXIT_OK, stderr
    _, _, events = (tmp_path / name for name in simulation_file_names("half_car_absorbers", "passive", "pothole"))
    with open(events) as f:
        rows = list(csv.DictReader(f))
    first = {}
    for row in rows:
        if row["direction"] == "enter":
            first.setdefault(row["surface"], float(row["t [s]"]))
    delay = (cars.HALF_CAR["a"] + cars.HALF_CAR["b"]) / 10.0
    assert abs(first["ktrear"] - first["ktfront"] - delay) < 0.02  # the same pothole, a wheelbase later


def test_simulate_designs_lqg_from_its_sensors(tmp_path):
    code, _, stderr = call_main("simulate", "absorber", "--control", "lqg", "--sensor", "sprung_acceleration=1e-4",
                                "--sensor", "suspension_stroke=1e-8", "--duration", "0.2", "--dt", "0.002",
                                "--out", tmp_path)
    assert code == cli.EXIT_OK, stderr
    assert (tmp_path / simulation_file_names("absorber", "lqg", "bump")[1]).stat().st_size > 0
