"""Interactive exploration of a model's designs in Jupyter: sliders, a design selector and live figures.

``avabsorber.explore("absorber")`` shows sliders for the absorber's tuning
(kd, cd), the suspension damping ratio xi, the weights rho1-rho3 and the
speed, a selector of the design kind and of the road class, and three
figures that follow them: J (eq. 12) against xi, the frequency responses of
the comfort, road-holding and travel outputs, and the comfort/road-holding
plane with the current design on the trade-off of the xi sweep; beside them
a table of r.m.s. values, the ISO 2631-1 a_w and J, now and at the start.

Two parts, so that the numbers are testable without a browser:

- :class:`Explorer`, the pure model: an :class:`ExplorerState` (every value,
  the design kind, the road class) goes in, :class:`ExplorerData` (every
  number a figure or the table shows) comes out.  Each update is one batched
  design over the swept axis (the xi grid: one call, not a Python loop) and
  one design at the current values for its responses and a_w.
- :class:`ExplorerApp`, the widget wiring (ipywidgets, the optional extra
  ``avabsorber[explore]``): one widget per slider and selector, whose change
  calls :meth:`Explorer.update` and redraws :class:`ExplorerFigure` (a
  matplotlib ``Figure`` outside pyplot, shown as a PNG image widget).

The damping ratio xi stands for the suspension damper c of a model with
parameters c, ms and k: c = 2 xi sqrt(ms k)
(:func:`~avabsorber.vehicle.designs.tuning.damping_from_ratio`).  The speed V
sets the road intensity W of the chosen class
(:func:`~avabsorber.vehicle.roads.road.road_intensity`) and, for a model
whose road contacts lie at several positions, the wheelbase delay.
"""

from __future__ import annotations

import io
import math
import numbers
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ..numerics._checks import _real_option
from ..numerics.outcome import _quiet_members
from ..vehicle.designs.design import design as _loop_of
from ..vehicle.designs.tuning import damping_from_ratio, damping_ratio
from ..vehicle.loop.closed_loop import CONTROLS
from ..vehicle.measures.frequency import frequency_response, road_displacement_response
from ..vehicle.measures.iso2631 import weighted_rms
from ..vehicle.models.model import load_model
from ..vehicle.roads.road import ISO_GD, PAPER_GR, ROAD_SOURCES, road_intensity
from ..vehicle.studies.sweep import _has_delay
from .pareto import nondominated

__all__ = ["XI", "SPEED", "Slider", "ExplorerState", "ExplorerData", "Explorer", "ExplorerFigure", "ExplorerApp", "table_rows",
           "explore"]

XI = "xi"  # the suspension damping ratio, standing for c
SPEED = "V"  # the speed [m/s]
_SELECTORS = ("control", "road_class")
# The paper's absorber explored by default: its sensors for an LQG design are those of the README's example
# (an accelerometer on the body, a stroke sensor), with their two-sided noise intensities [unit^2 s].
_ABSORBER_SENSORS = MappingProxyType({"sprung_acceleration": 1e-6, "suspension_stroke": 1e-10})
_ABSORBER_SLIDERS = ("kd", "cd", XI, "rho1", "rho2", "rho3", SPEED)
_XI_RANGE = (0.05, 1.5)  # Figure 2's abscissa
_SPEED_RANGE = (5.0, 50.0)
_DECADE = 10.0  # a parameter's or weight's default slider spans its value / 10 to its value * 10
_ROLES = ("comfort", "road_holding", "travel")
_IMPORT_HINT = "pip install 'avabsorber[explore]'"


@dataclass(frozen=True)
class Slider:
    """A slider of a positive quantity: its name, range [low, high] and scale.

    Attributes
    ----------
    name : str
        A parameter or weight of the model, ``"xi"`` or ``"V"``.
    low, high : float
        The range, 0 < low < high, finite.
    log : bool
        Logarithmic (weights, stiffnesses, dampers: they span decades) or linear (xi, V).
    label : str
        What the widget shows.
    """

    name: str
    low: float
    high: float
    log: bool
    label: str

    def grid(self, points: int) -> np.ndarray:
        """``points`` values across the range: geometric on a log slider, even on a linear one."""
        return (np.geomspace if self.log else np.linspace)(self.low, self.high, points)


@dataclass(frozen=True)
class ExplorerState:
    """What the widgets set: every value, the design kind and the road class.

    ``values`` holds every parameter and weight of the model (with ``xi`` in
    place of c where the model has c, ms and k) and the speed ``V``.
    """

    values: Mapping
    control: str
    road_class: str


@dataclass(frozen=True)
class ExplorerData:
    """Everything the figures and the table show for one state.

    Attributes
    ----------
    state : ExplorerState
    axis : str
        The swept slider (``"xi"`` by default).
    grid : ndarray, shape (N,)
        Its values.
    J_grid : ndarray, shape (N,)
        J (eq. 12) of the design at each grid value, the other values as in the state (NaN where it failed).
    rms_grid : dict
        {output: ndarray (N,)}, r.m.s. on the road.
    W : float
        The road intensity of the state's class and speed [m^2/s].
    J : float
        J of the design at the state.
    rms : dict
        {output: r.m.s.} of that design.
    a_w : float or None
        Its ISO 2631-1 weighted comfort acceleration [m/s^2] (None for a model without a comfort output).
    frequency : ndarray, shape (F,)
        [Hz].
    response : dict
        {output: |H|, ndarray (F,)} per unit road displacement (the first road track).
    comfort, road_holding : str or None
        The outputs of the trade-off plane (by their roles).
    front : ndarray of bool, shape (N,)
        The grid points that no other grid point beats in both comfort and road holding.
    failed : str
        Why the design at the state failed ("" when it did not; its numbers are then NaN).
    """

    state: ExplorerState
    axis: str
    grid: np.ndarray
    J_grid: np.ndarray
    rms_grid: dict
    W: float
    J: float
    rms: dict
    a_w: float | None
    frequency: np.ndarray
    response: dict
    comfort: str | None
    road_holding: str | None
    front: np.ndarray
    failed: str = ""

    @property
    def current(self) -> float:
        """The swept slider's value at the state."""
        return float(self.state.values[self.axis])

    @property
    def best(self) -> float:
        """The grid value of least J (NaN where every grid point failed)."""
        finite = np.isfinite(self.J_grid)
        return float(self.grid[finite][np.argmin(self.J_grid[finite])]) if finite.any() else math.nan


class Explorer:
    """The pure model of the explorer: sliders, selectors, state and the computation of each state.

    Parameters
    ----------
    model : str, path or Model
        ``"absorber"`` (the paper's, by default) or any model; the values of
        a model other than the paper's absorber are required.
    sliders : sequence of str or mapping {name: (low, high) or None}, optional
        The values the user moves: parameters and weights of the model,
        ``"xi"`` (for c, where the model has c, ms and k) and ``"V"``; a
        range (low, high) with 0 < low < high, or None for the default
        (value / 10 to value * 10 on a log scale; xi 0.05 to 1.5; V 5 to
        50 m/s).  By default: kd, cd (where the model has them), xi, the
        weights and V.
    control : str, optional
        The design kind at the start (LQR where the model has an actuator, else passive).
    controls : sequence of str or mapping {control: {keyword: value}}, optional
        The kinds the selector offers (those of :func:`~avabsorber.vehicle.design`),
        each with the keywords its design needs (``{"lqg": {"sensors": {...}}}``;
        an LQG filter is designed for the state's road intensity).  By default
        passive, LQR and frequency-shaped LQR, and for the paper's absorber an
        LQG design from a body accelerometer and a stroke sensor.
    road : tuple (source, class)
        ``("iso", "C")`` by default: whose table the class is read in
        (``"iso"`` or ``"paper"``) and the class at the start.
    axis : str, optional
        The slider swept in the figure of J (``"xi"`` by default, where there is one).
    points : int
        Grid points of that sweep (61 by default: one update of the paper's
        absorber within 100 ms for every default kind).
    outputs : sequence of str, optional
        The outputs whose frequency responses are shown (by default those
        whose role is comfort, road holding or travel).
    frequencies : array_like, optional
        [Hz], positive and finite (200 points from 0.1 to 100 Hz by default).
    **values
        The model's parameters and weights (``xi`` instead of c allowed) and
        ``V`` [m/s]; for the paper's absorber they replace its values (Table
        1, eq. 17, c = copt, the active weights of Section 4.1, 25 m/s).
    """

    def __init__(self, model="absorber", sliders=None, *, control: str | None = None, controls=None,
                 road=("iso", "C"), axis: str | None = None, points: int = 61, outputs=None, frequencies=None,
                 **values) -> None:
        self.model = load_model(model)
        self.uses_xi = {"c", "ms", "k"} <= set(self.model.parameters)
        self.delayed = _has_delay(self.model)
        self.source, road_class = _road(road)
        self.road_classes = tuple(ISO_GD if self.source == "iso" else PAPER_GR)
        start = self._values(values)
        self.sliders = self._sliders(sliders, start)
        self.controls = self._controls(controls)
        control = self._control(control)
        self.axis = self._axis(axis)
        self.points = _points(points)
        self.grid = self.sliders[self.axis].grid(self.points)
        self.outputs = self._outputs(outputs)
        self.frequency = _frequencies(frequencies)
        self.state = ExplorerState(MappingProxyType(start), control, road_class.upper())
        self.data = self.start = self.compute(self.state)
        if self.start.failed:
            raise ValueError(f"explore: the design at the start ({control}) failed: {self.start.failed}")

    # ------------------------------------------------------------------ the state

    def update(self, **changes) -> ExplorerData:
        """Set sliders (by name), ``control`` or ``road_class``; recompute and return the new data.

        A slider's value must lie in its range; the state is unchanged when
        a change is refused.
        """
        values = dict(self.state.values)
        control, road_class = self.state.control, self.state.road_class
        for name, value in changes.items():
            if name == "control":
                control = self._control(value)
            elif name == "road_class":
                road_class = _road((self.source, value))[1].upper()
            elif name in self.sliders:
                values[name] = _in_range(self.sliders[name], value)
            else:
                raise KeyError(f"explore: {name!r} is no slider or selector of this explorer; its sliders are "
                               f"{', '.join(self.sliders)} and its selectors {', '.join(_SELECTORS)}")
        self.state = ExplorerState(MappingProxyType(values), control, road_class)
        self.data = self.compute(self.state)
        return self.data

    def design_values(self, state: ExplorerState | None = None, **overrides) -> dict:
        """The keywords of :func:`~avabsorber.vehicle.design` at a state: xi as c, V as ``speed`` (delayed models).

        ``overrides`` replace state values first (an array sweeps them).
        """
        values = dict((self.state if state is None else state).values, **overrides)
        V = values.pop(SPEED)
        if self.uses_xi:
            values["c"] = damping_from_ratio(values.pop(XI), values["ms"], values["k"])
        return values | ({"speed": V} if self.delayed else {})

    def intensity(self, state: ExplorerState | None = None, V=None) -> np.ndarray:
        """W [m^2/s] of the state's road class at its speed (or at ``V``)."""
        state = self.state if state is None else state
        return road_intensity((self.source, state.road_class), state.values[SPEED] if V is None else V)

    def design_options(self, control: str, W) -> dict:
        """The control's own keywords (an LQG filter designed for the road intensity W)."""
        options = dict(self.controls[control])
        return options | {"W": W} if control == "lqg" else options

    # ------------------------------------------------------------------ the computation

    def compute(self, state: ExplorerState) -> ExplorerData:
        """Every number the figures and table show at ``state`` (see :class:`ExplorerData`)."""
        grid_W = self.intensity(state, self.grid) if self.axis == SPEED else self.intensity(state)
        with _quiet_members():
            # one batched design over the swept axis; grid points that fail are NaN, not an error
            loop = _loop_of(self.model, state.control, errors="nan",
                            **self.design_options(state.control, grid_W),
                            **self.design_values(state, **{self.axis: self.grid}))
            X = loop.state_covariance(grid_W, errors="nan")
            J_grid = np.asarray(loop.J(X=X, errors="nan"), dtype=float)
            rms_grid = {o: np.asarray(v, dtype=float) for o, v in loop.rms(X=X, errors="nan").items()}
        W = float(self.intensity(state))
        comfort, road_holding = self._role("comfort"), self._role("road_holding")
        measures, failed = self._current(state, W, comfort)
        front = np.zeros(self.grid.size, dtype=bool)
        if comfort and road_holding:
            pairs = np.column_stack([rms_grid[comfort], rms_grid[road_holding]])
            finite = np.isfinite(pairs).all(axis=1)
            if finite.any():
                front[finite] = nondominated(pairs[finite])
        return ExplorerData(
            state=state, axis=self.axis, grid=self.grid, J_grid=J_grid, rms_grid=rms_grid, W=W, J=measures[0],
            rms=measures[1], a_w=measures[2], frequency=self.frequency, response=measures[3], comfort=comfort,
            road_holding=road_holding, front=front, failed=failed)

    def _current(self, state: ExplorerState, W: float, comfort: str | None) -> tuple:
        """((J, rms, a_w, responses), why it failed or "") of the one design at the state."""
        omega = 2 * np.pi * self.frequency
        try:
            loop = _loop_of(self.model, state.control, **self.design_options(state.control, W),
                            **self.design_values(state))
            X = loop.state_covariance(W)
            J = float(loop.J(X=X))
            rms = {o: float(v) for o, v in loop.rms(X=X).items()}
            a_w = float(weighted_rms(loop, W)) if comfort else None
            H = road_displacement_response(frequency_response(loop, omega=omega), omega)
            response = {o: np.abs(H[:, loop.output_index(o), 0]) for o in self.outputs}
            return (J, rms, a_w, response), ""
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            nan = np.full(self.frequency.size, np.nan)
            return (math.nan, {o: math.nan for o in self.model.outputs}, math.nan if comfort else None,
                    {o: nan for o in self.outputs}), str(exc)

    def _role(self, role: str) -> str | None:
        outputs = self.model.outputs_with_role(role)
        return outputs[0] if outputs else None

    # ------------------------------------------------------------------ checks of the arguments

    def _values(self, values: dict) -> dict:
        """Every value of the state (xi for c, V), the paper's absorber's by default; named errors."""
        model, values = self.model, dict(values)
        if model.name == "absorber":
            defaults = _paper_absorber_values()
            if XI in values:
                defaults.pop("c")  # the given xi stands for it
            values = defaults | values
        if self.uses_xi:
            if XI in values and "c" in values:
                raise TypeError("explore: give c or xi (the damping ratio that stands for c), not both")
        elif XI in values:
            raise TypeError(f"explore: xi stands for the suspension damper c of a model with parameters c, ms and "
                            f"k; {model.name} has {', '.join(model.parameters)}")
        values.setdefault(SPEED, 25.0)
        speed = _positive(SPEED, values.pop(SPEED))
        xi = values.pop(XI, None)
        if xi is not None:
            values["c"] = 1.0  # a stand-in for the check of the names below
        model.split_values(values)  # names the unknown and the missing ones
        out = {}
        for name, value in values.items():
            out[name] = _real(name, value)
            if out[name] < 0:
                raise ValueError(f"explore: {name} must be finite and nonnegative; got {value!r}")
        if self.uses_xi:
            c = out.pop("c")
            out[XI] = _positive(XI, xi) if xi is not None else float(damping_ratio(c, out["ms"], out["k"]))
        out[SPEED] = speed
        return out

    def _sliders(self, sliders, start: dict) -> dict:
        names = self._default_sliders() if sliders is None else sliders
        if isinstance(names, str) or not isinstance(names, (Mapping, list, tuple)):
            raise TypeError(f"sliders must be a sequence of names or a mapping {{name: (low, high) or None}}; got "
                            f"{type(sliders).__name__} {sliders!r:.60}")
        ranges = dict(names) if isinstance(names, Mapping) else dict.fromkeys(names)
        known = tuple(n for n in start)
        out = {}
        for name, given in ranges.items():
            if name not in start:
                hint = " (xi stands for c: give xi)" if name == "c" and self.uses_xi else ""
                raise ValueError(f"sliders: {name!r} is no value of {self.model.name}{hint}; the sliders can be "
                                 f"{', '.join(known)}")
            low, high = _default_range(name, start[name]) if given is None else _range(name, given)
            slider = Slider(name, low, high, name not in (XI, SPEED), self._label(name))
            _in_range(slider, start[name], where=f"sliders[{name!r}]: the start value")
            out[name] = slider
        if not out:
            raise ValueError("sliders: give at least one slider")
        return out

    def _default_sliders(self) -> tuple:
        if self.model.name == "absorber":
            return _ABSORBER_SLIDERS
        tuning = tuple(n for n in ("kd", "cd") if n in self.model.parameters)
        return tuning + ((XI,) if self.uses_xi else ()) + tuple(self.model.weights) + (SPEED,)

    def _label(self, name: str) -> str:
        units = dict(zip(self.model.parameters, self.model.parameter_units)) | {SPEED: "m/s"}
        unit = units.get(name, "")
        return f"{name} [{unit}]" if unit else name

    def _controls(self, controls) -> dict:
        model = self.model
        if controls is None:
            if model.m == 0:
                controls = ("passive",)
            else:
                controls = {"passive": {}, "lqr": {}, "shaped": {}}
                if model.name == "absorber":
                    controls["lqg"] = {"sensors": dict(_ABSORBER_SENSORS)}
        if isinstance(controls, str) or not isinstance(controls, (Mapping, list, tuple)):
            raise TypeError(f"controls must be a sequence of design kinds or a mapping {{kind: {{keyword: value}}}}; "
                            f"got {type(controls).__name__} {controls!r:.60}")
        pairs = dict(controls) if isinstance(controls, Mapping) else dict.fromkeys(controls)
        out = {}
        for kind, options in pairs.items():
            if kind not in CONTROLS:
                raise ValueError(f"controls: {kind!r} is no design kind; the kinds are {', '.join(CONTROLS)}")
            if kind != "passive" and model.m == 0:
                raise ValueError(f"controls: {model.name} has no actuator, so {kind!r} cannot be designed "
                                 "(only 'passive')")
            options = {} if options is None else options
            if not isinstance(options, Mapping):
                raise TypeError(f"controls[{kind!r}] must be a mapping of its design's keywords; got "
                                f"{type(options).__name__}")
            if kind == "lqg" and "W" in options:
                raise TypeError("controls['lqg']: W is the road intensity of the state (its class and speed); "
                                "give only sensors=")
            out[kind] = MappingProxyType(dict(options))
        if not out:
            raise ValueError("controls: give at least one design kind")
        return out

    def _control(self, control) -> str:
        if control is None:
            return "lqr" if "lqr" in self.controls else next(iter(self.controls))
        if not isinstance(control, str) or control not in self.controls:
            raise ValueError(f"control must be one of the explorer's kinds {', '.join(self.controls)}; got "
                             f"{control!r:.60}")
        return control

    def _axis(self, axis) -> str:
        if axis is None:
            return XI if XI in self.sliders else next(iter(self.sliders))
        if not isinstance(axis, str) or axis not in self.sliders:
            raise ValueError(f"axis must be one of the sliders {', '.join(self.sliders)}; got {axis!r:.60}")
        return axis

    def _outputs(self, outputs) -> tuple:
        if outputs is None:
            return tuple(o for o in self.model.outputs if self.model.output_roles[o] in _ROLES)
        if isinstance(outputs, str) or not isinstance(outputs, (list, tuple)):
            raise TypeError(f"outputs must be a sequence of output names of {self.model.name}; got "
                            f"{type(outputs).__name__} {outputs!r:.60}")
        for name in outputs:
            self.model.output_index(name)  # a KeyError naming the model's outputs
        if not outputs:
            raise ValueError("outputs: give at least one output")
        return tuple(outputs)


# --------------------------------------------------------------------------- argument checks


def _paper_absorber_values() -> dict:
    """Table 1, md = ms / 20, eq. (17) and c = copt; the active weights of Section 4.1; 25 m/s."""
    from .paper import data as paper

    p = paper.reference_parameters()
    values = {k: p[k] for k in ("ms", "mn", "md", "k", "kp", "kd", "cd")} | {"c": p["copt"]}
    return values | dict(paper.WEIGHTS_ACTIVE) | {SPEED: paper.ROAD["V"]}


def _real(name: str, value) -> float:
    return _real_option(f"explore: {name}", value, positive=False)


def _positive(name: str, value) -> float:
    return _real_option(f"explore: {name}", value)


def _units(model) -> dict:
    """{output: unit} of a model ("" where it records none)."""
    return dict(zip(model.outputs, model.output_units or ("",) * len(model.outputs)))


def _range(name: str, given) -> tuple:
    where = f"sliders[{name!r}]"
    try:
        low, high = given
    except (TypeError, ValueError):
        raise TypeError(f"{where} must be a range (low, high) of two numbers or None; got {given!r:.60}") from None
    pair = []
    for bound in (low, high):
        if isinstance(bound, (bool, np.bool_)) or not isinstance(bound, numbers.Real) or not math.isfinite(bound):
            raise ValueError(f"{where} must be a range (low, high) of finite numbers with 0 < low < high; got "
                             f"{given!r:.60}")
        pair.append(float(bound))
    if not 0 < pair[0] < pair[1]:
        raise ValueError(f"{where} must be a range (low, high) with 0 < low < high (every slider is a positive "
                         f"physical quantity); got {given!r:.60}")
    return tuple(pair)


def _default_range(name: str, value: float) -> tuple:
    if name == XI:
        return min(_XI_RANGE[0], value), max(_XI_RANGE[1], value)
    if name == SPEED:
        return min(_SPEED_RANGE[0], value), max(_SPEED_RANGE[1], value)
    if value <= 0:
        raise ValueError(f"sliders[{name!r}]: its value is {value!r}, so the default range value / 10 to "
                         "value * 10 is empty; give a range (low, high)")
    return value / _DECADE, value * _DECADE


def _in_range(slider: Slider, value, where: str | None = None) -> float:
    where = where or f"explore: {slider.name}"
    value = _real(slider.name, value)
    # a slider's ends as the widget reports them differ from the range in the last bits
    tol = 1e-9 * slider.high
    if not slider.low - tol <= value <= slider.high + tol:
        raise ValueError(f"{where} must lie in the slider's range [{slider.low:g}, {slider.high:g}]; got {value!r}")
    return min(max(value, slider.low), slider.high)


def _road(road) -> tuple:
    if not (isinstance(road, tuple) and len(road) == 2 and all(isinstance(r, str) for r in road)):
        raise TypeError(f"road must be a tuple (source, class) such as ('iso', 'C'); got {road!r:.60}")
    source, road_class = road
    if source not in ROAD_SOURCES:
        raise ValueError(f"road: the source must be one of {', '.join(ROAD_SOURCES)}; got {source!r:.40}")
    road_intensity(road, 1.0)  # names an unknown class
    return source, road_class


def _points(points) -> int:
    if isinstance(points, (bool, np.bool_)) or not isinstance(points, numbers.Integral) or not 2 <= points <= 10_000:
        raise ValueError(f"points must be an integer from 2 to 10000 (grid points of the sweep); got {points!r:.40}")
    return int(points)


def _frequencies(frequencies) -> np.ndarray:
    if frequencies is None:
        return np.geomspace(0.1, 100.0, 200)
    try:
        f = np.array(frequencies, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"frequencies must be a 1-D array of frequencies [Hz]; got {frequencies!r:.60}") from None
    if f.ndim != 1 or f.size == 0 or not np.isfinite(f).all() or (f <= 0).any():
        raise ValueError(f"frequencies must be a nonempty 1-D array of finite positive frequencies [Hz]; got "
                         f"shape {f.shape}{'' if f.ndim != 1 or not f.size else f', smallest {f.min():g}'}")
    return f


# --------------------------------------------------------------------------- the figures


_NOW = dict(color="black", linewidth=1.6)
_START = dict(color="0.6", linewidth=1.2, linestyle="--")
_OUTPUT_COLORS = ("black", "tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")


class ExplorerFigure:
    """The explorer's three panels on one matplotlib ``Figure`` (outside pyplot), redrawn in place.

    J against the swept slider (the current design marked red, the start
    dashed); the frequency responses per unit road displacement (now solid,
    start dashed); comfort against road holding over the sweep (its
    non-dominated points dark, the current design red, the start a cross).
    ``lines`` names every artist whose data :meth:`update` sets.
    """

    def __init__(self, explorer: Explorer, dpi: int = 80) -> None:
        from matplotlib.figure import Figure

        from .figures import RC

        import matplotlib

        self.explorer = explorer
        with matplotlib.rc_context(RC):
            self.figure = Figure(figsize=(12.0, 3.8), dpi=dpi)
            self.figure.subplots_adjust(left=0.06, right=0.99, bottom=0.14, top=0.92, wspace=0.28)
            self.axes = self.figure.subplots(1, 3)
        ax_J, ax_H, ax_P = self.axes
        data, start = explorer.data, explorer.start
        slider = explorer.sliders[data.axis]
        lines = {"J_start": ax_J.plot(start.grid, start.J_grid, **_START, label="start")[0],
                 "J": ax_J.plot(data.grid, data.J_grid, **_NOW, label="now")[0],
                 "J_current": ax_J.plot([data.current], [data.J], "o", color="tab:red", label="current design")[0]}
        ax_J.set_xlabel(slider.label)
        ax_J.set_ylabel("J (eq. 12)")
        if slider.log:
            ax_J.set_xscale("log")
        _plain_log_ticks(ax_J)
        units = _units(explorer.model)
        for i, name in enumerate(explorer.outputs):
            color = _OUTPUT_COLORS[i % len(_OUTPUT_COLORS)]
            lines[f"H_start:{name}"] = ax_H.plot(start.frequency, start.response[name], color=color, linewidth=1.0,
                                                 linestyle="--", alpha=0.6)[0]
            lines[f"H:{name}"] = ax_H.plot(data.frequency, data.response[name], color=color, linewidth=1.5,
                                           label=f"{name.replace('_', ' ')} [{units.get(name, '')} per m]")[0]
        ax_H.set_xscale("log")
        ax_H.set_yscale("log")
        ax_H.set_xlabel("frequency [Hz]")
        ax_H.set_ylabel("|H| per unit road displacement")
        ax_H.legend(fontsize=7)
        ax_H.set_title("now (solid), start (dashed)", fontsize=8)
        _plain_log_ticks(ax_H)
        if data.comfort and data.road_holding:
            x, y = data.road_holding, data.comfort
            lines["P_sweep"] = ax_P.plot(data.rms_grid[x], data.rms_grid[y], "-", color="0.7", linewidth=1.0,
                                         label=f"sweep over {data.axis}")[0]
            lines["P_front"] = ax_P.plot(data.rms_grid[x][data.front], data.rms_grid[y][data.front], ".",
                                         color="black", label="not dominated")[0]
            lines["P_start"] = ax_P.plot([start.rms[x]], [start.rms[y]], "x", color="0.3", markersize=8,
                                         label="start")[0]
            lines["P_current"] = ax_P.plot([data.rms[x]], [data.rms[y]], "o", color="tab:red",
                                           label="current design")[0]
            ax_P.set_xlabel(f"r.m.s. {x.replace('_', ' ')} [{units.get(x, '')}]")
            ax_P.set_ylabel(f"r.m.s. {y.replace('_', ' ')} [{units.get(y, '')}]")
            ax_P.set_title(f"{data.axis} sweep; dark: undominated; red: now; x: start", fontsize=8)
        else:
            ax_P.set_axis_off()
            ax_P.text(0.5, 0.5, f"{explorer.model.name} has no comfort and road-holding outputs", ha="center",
                      transform=ax_P.transAxes)
        self.lines = lines
        self.update(data)

    def update(self, data: ExplorerData) -> None:
        """Set every line's data from ``data`` and rescale the axes."""
        lines = self.lines
        lines["J"].set_data(data.grid, data.J_grid)
        lines["J_current"].set_data([data.current], [data.J])
        for name in self.explorer.outputs:
            lines[f"H:{name}"].set_data(data.frequency, data.response[name])
        if "P_sweep" in lines:
            x, y = data.rms_grid[data.road_holding], data.rms_grid[data.comfort]
            lines["P_sweep"].set_data(x, y)
            lines["P_front"].set_data(x[data.front], y[data.front])
            lines["P_current"].set_data([data.rms[data.road_holding]], [data.rms[data.comfort]])
        state = data.state
        self.axes[0].set_title(f"{state.control}, {self.explorer.source.upper()} class {state.road_class}, "
                               f"V = {state.values[SPEED]:.3g} m/s" + (" (failed)" if data.failed else "")
                               + "; red: now, dashed: start", fontsize=8)
        for ax in self.axes:
            ax.relim()
            ax.autoscale_view()

    def png(self) -> bytes:
        """The figure as PNG bytes (its own Agg canvas: no pyplot, no backend switch)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        buffer = io.BytesIO()
        FigureCanvasAgg(self.figure).print_png(buffer)
        return buffer.getvalue()


def _plain_log_ticks(ax) -> None:
    """Log axes with plain-number tick labels and no minor ticks: mathtext labels and the minor ticks
    cost most of a redraw (the legends most of the rest, so only the responses have one)."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    plain = FuncFormatter(lambda value, _: f"{value:g}")
    for axis, scale in ((ax.xaxis, ax.get_xscale()), (ax.yaxis, ax.get_yscale())):
        if scale == "log":
            axis.set_major_formatter(plain)
            axis.set_minor_locator(NullLocator())


def table_rows(data: ExplorerData, start: ExplorerData, units: Mapping) -> list:
    """(quantity, unit, now, start, change in percent) for J, a_w and every output's r.m.s."""
    rows = [("J (eq. 12)", "", data.J, start.J)]
    if data.a_w is not None:
        rows.append(("a_w (ISO 2631-1, Wk)", "m/s^2", data.a_w, start.a_w))
    rows += [(f"r.m.s. {o.replace('_', ' ')}", units.get(o, ""), data.rms[o], start.rms[o]) for o in data.rms]
    return [(q, u, now, then, 100 * (now / then - 1) if then else math.nan) for q, u, now, then in rows]


def _table_html(rows: list) -> str:
    head = "<tr><th style='text-align:left'>quantity</th><th>unit</th><th>now</th><th>start</th><th>change</th></tr>"
    body = "".join(f"<tr><td>{q}</td><td>{u}</td><td>{now:.4g}</td><td>{then:.4g}</td><td>{change:+.1f} %</td></tr>"
                   for q, u, now, then, change in rows)
    return f"<table style='font-size:12px'>{head}{body}</table>"


# --------------------------------------------------------------------------- the widgets


def _ipywidgets():
    try:
        import ipywidgets
    except ImportError as exc:
        raise ImportError(f"avabsorber.explore needs ipywidgets (the optional extra 'explore'): {_IMPORT_HINT}") \
            from exc
    return ipywidgets


class ExplorerApp:
    """The widgets of an :class:`Explorer`: sliders and selectors whose changes redraw the figure and table.

    ``widgets`` maps each slider's name, ``"control"`` and ``"road_class"``
    to its widget; setting a widget's ``value`` (a user's drag, or code)
    calls :meth:`Explorer.update` and redraws.  ``image`` shows
    :class:`ExplorerFigure` as a PNG, ``table`` the r.m.s./a_w/J table,
    ``status`` the time of the last update or why it failed.  Displayed in
    Jupyter as ``box``.  Change the state through the widgets: a call of
    ``app.explorer.update`` leaves the widgets and the figure as they were.
    """

    def __init__(self, explorer: Explorer) -> None:
        import time

        w = _ipywidgets()
        self._time = time.perf_counter
        self.explorer = explorer
        self.figure = ExplorerFigure(explorer)
        self.units = _units(explorer.model)
        state = explorer.state
        self.widgets = {}
        style = {"description_width": "90px"}
        layout = w.Layout(width="380px")
        for name, s in explorer.sliders.items():
            common = dict(description=s.label, continuous_update=False, readout_format=".3g", style=style,
                          layout=layout)
            if s.log:
                lo, hi = math.log10(s.low), math.log10(s.high)
                widget = w.FloatLogSlider(value=state.values[name], base=10, min=lo, max=hi, step=(hi - lo) / 200,
                                          **common)
            else:
                widget = w.FloatSlider(value=state.values[name], min=s.low, max=s.high, step=(s.high - s.low) / 200,
                                       **common)
            self.widgets[name] = widget
        self.widgets["control"] = w.Dropdown(options=list(explorer.controls), value=state.control,
                                             description="design", style=style, layout=layout)
        self.widgets["road_class"] = w.Dropdown(options=list(explorer.road_classes), value=state.road_class,
                                                description=f"{explorer.source.upper()} class", style=style,
                                                layout=layout)
        self.image = w.Image(format="png")
        self.table = w.HTML()
        self.status = w.HTML()
        for name, widget in self.widgets.items():
            widget.observe(lambda change, name=name: self._changed(name, change["new"]), names="value")
        self.box = w.VBox([w.HBox([w.VBox(list(self.widgets.values())), w.VBox([self.table, self.status])]),
                           self.image])
        self._show(explorer.data, None)

    def _changed(self, name: str, value) -> None:
        t0 = self._time()
        try:
            data = self.explorer.update(**{name: value})
        except (ValueError, TypeError, KeyError) as exc:
            self.status.value = f"<span style='color:#b00'>refused: {exc}</span>"
            return
        self._show(data, self._time() - t0)

    def _show(self, data: ExplorerData, seconds: float | None) -> None:
        self.figure.update(data)
        self.image.value = self.figure.png()
        self.table.value = _table_html(table_rows(data, self.explorer.start, self.units))
        if data.failed:
            self.status.value = f"<span style='color:#b00'>the design failed: {data.failed}</span>"
        else:
            took = "the start" if seconds is None else f"computed in {1e3 * seconds:.0f} ms"
            self.status.value = f"{took}; least J of the sweep at {data.axis} = {data.best:.3g}"

    def _repr_mimebundle_(self, **kwargs):
        return self.box._repr_mimebundle_(**kwargs)


def explore(model="absorber", sliders=None, **options) -> ExplorerApp:
    """Explore a model's designs in Jupyter: sliders, a design selector and live figures (ipywidgets).

    Parameters
    ----------
    model : str, path or Model
        ``"absorber"`` (the paper's) by default.
    sliders : sequence of str or mapping {name: (low, high) or None}, optional
        The values to move (see :class:`Explorer`).
    **options
        ``control``, ``controls``, ``road``, ``axis``, ``points``, ``outputs``,
        ``frequencies`` and the model's values, as for :class:`Explorer`.

    Returns
    -------
    ExplorerApp
        Shown by Jupyter as its widgets; ``app.explorer`` is the pure model,
        ``app.widgets[name].value = ...`` moves a slider from code.

    Raises
    ------
    ImportError
        Without ipywidgets (``pip install 'avabsorber[explore]'``).
    """
    _ipywidgets()  # before any computation: the missing extra is named first
    return ExplorerApp(Explorer(model, sliders, **options))
