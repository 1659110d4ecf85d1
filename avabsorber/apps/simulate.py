"""``avabsorber simulate``: one design of a model over a bump, a pothole or an ISO 8608 road, nonlinear.

The design (passive, LQR, a semi-active law, ...) is made on the linear model
and judged by the nonlinear simulation
(:func:`~avabsorber.vehicle.measures.nonlinear_simulation.simulate_nonlinear`: the
layout's stops, unilateral tyres, asymmetric dampers, actuator limits and
semi-active dampers).  The command writes the time histories as CSV (one
column per output, actuator force and element force, and a second file of the
located events) and a figure with the events marked, and prints what a ride
engineer reads off (a_w, VDV, peak travel, minimum tyre load, lift-off, stop
contacts, time at the force limit, actuator power).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..vehicle.designs.design import design
from ..vehicle.measures.nonlinear_simulation import NonlinearRun, simulate_nonlinear
from ..vehicle.roads import profiles

__all__ = ["PROFILES", "SimulationCase", "profile_road", "simulate_case", "write_time_histories",
           "simulation_file_names"]

PROFILES = ("bump", "pothole", "iso")


@dataclass(frozen=True)
class SimulationCase:
    """What ``avabsorber simulate`` ran: the model, design, road and its nonlinear run."""

    model: str
    control: str
    profile: str
    values: dict
    run: NonlinearRun


def profile_road(profile: str, V: float, dt: float, duration: float, *, height: float = 0.05,
                 length: float = 0.5, road_class: str = "C", seed: int = 0, start: float = 0.2,
                 left_right: bool = False):
    """The road of ``profile``: a cosine bump (``height`` high, ``length`` long), a pothole (``height``
    deep, ``length`` long, half-cosine edges of a quarter of its length each), both starting at ``start``
    seconds, or an ISO 8608 profile of ``road_class`` (seeded; independent left and right tracks with
    ``left_right``)."""
    if profile == "bump":
        return profiles.bump(height, length, V, dt, duration, start=start)
    if profile == "pothole":
        return profiles.pothole(height, length, V, dt, duration, edge=length / 4, start=start)
    if profile == "iso":
        return profiles.iso8608_profile(road_class, V, dt, duration, left_right=left_right,
                                        rng=np.random.default_rng(seed))
    raise ValueError(f"profile must be one of {', '.join(PROFILES)}; got {profile!r}")


def simulate_case(model, control: str, road, values: dict, *, design_options: dict | None = None,
                  nonlinear_values: dict | None = None, limits: bool = True) -> SimulationCase:
    """Design ``control`` on the linear model at ``values`` and simulate it nonlinearly over ``road``.

    A model whose road contacts have recorded positions (a half or full car) is designed at the road's
    speed, its rear contacts fed the front track late by the wheelbase delay; a road of one track drives
    every track of such a loop (a bump across the whole width).
    """
    options = dict(design_options or {})
    if len(model.disturbances) > 1 and any(model.road_positions):
        options.setdefault("speed", road.speed)
    loop = design(model, control, **options, **values)
    tracks = None
    if len(road.tracks) == 1 and loop.tracks.q > 1:
        tracks = road.tracks * loop.tracks.q
    run = simulate_nonlinear(loop, road, limits=limits, values=nonlinear_values, tracks=tracks)
    return SimulationCase(loop.model.name, control, road.description, dict(values), run)


def simulation_file_names(model: str, control: str, profile: str) -> tuple:
    """(figure, time histories, events) file names of one simulation."""
    stem = f"simulate_{model}_{control}_{profile}"
    return f"{stem}.png", f"{stem}.csv", f"{stem}_events.csv"


def write_time_histories(run: NonlinearRun, path: Path, events_path: Path) -> None:
    """The run's samples as CSV (t, every output, force and command of every actuator, every element's
    force) and its located events (surface, time, direction) as a second CSV; one design, one road."""
    if run.state.ndim != 2:
        raise ValueError(f"write_time_histories: one design and one road; the run has shape {run.shape}")
    columns = {"t [s]": run.t}
    for name, y in run.outputs.items():
        columns[name] = y
    for i, a in enumerate(run.actuators):
        columns[f"{a} force [N]"] = run.force[:, i]
        columns[f"{a} command [N]"] = run.command[:, i]
    for j, name in enumerate(run.elements):
        columns[f"{name} force [N]"] = run.element_force[:, j]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in zip(*columns.values()):
            w.writerow([f"{v:.9g}" for v in row])
    with open(events_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["surface", "t [s]", "direction"])
        rows = sorted((float(t), name, int(s)) for name, (_, times, dirs) in run.events.items()
                      for t, s in zip(times, dirs))
        for t, name, s in rows:
            w.writerow([name, f"{t:.9g}", "enter" if s > 0 else "leave"])
