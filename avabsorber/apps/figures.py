"""The paper's Figures 2-6, 8 and 9 from a :class:`~avabsorber.apps.paper.reproduce.Reproduction`,
the comparison's figures (the quarter-car layouts, :func:`write_comparison_figure`; the half and full
cars, :func:`write_cars_figure`) and the figure of ``avabsorber plot`` (:func:`write_model_figure`).

Line styles follow the paper: conventional suspension dashed black, passive
absorber solid grey, active absorber solid black; in Figures 5, 8 and 9 the
other system (standard suspension, active suspension) is solid grey.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["FIGURES", "COMPARISON_FIGURE", "CARS_FIGURE", "RC", "write_figures", "write_comparison_figure",
           "write_cars_figure", "write_model_figure", "write_simulation_figure"]

FIGURES = (
    "fig2_J_vs_damping.png",
    "fig3_frequency_response.png",
    "fig4_comfort_handling.png",
    "fig5_time_response.png",
    "fig6_absorber_stroke_power.png",
    "fig8_active_suspension.png",
    "fig9_control_force.png",
)

COMPARISON_FIGURE = "compare_layouts.png"
CARS_FIGURE = "compare_cars.png"

STYLE = {
    "conventional": dict(color="black", linestyle="--", linewidth=1.4, label="conventional (c = copt)"),
    "passive_absorber": dict(color="0.55", linestyle="-", linewidth=1.8, label="passive absorber"),
    "active_absorber": dict(color="black", linestyle="-", linewidth=1.6, label="active absorber"),
    "active_suspension": dict(color="0.55", linestyle="-", linewidth=1.8, label="active suspension"),
}
PANELS = (
    ("sprung_acceleration", "sprung-mass acceleration\n[(m/s²) per m/s]"),
    ("suspension_stroke", "suspension stroke\n[m per m/s]"),
    ("tyre_deflection", "tyre deflection\n[m per m/s]"),
)


# Applied under matplotlib.rc_context while a figure is built and saved: the user's rcParams and backend
# are left alone (no pyplot, no matplotlib.use), so a notebook's inline backend keeps working.
RC = {"figure.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "savefig.bbox": "tight"}


def _figure(**kwargs):
    """A figure outside pyplot's state: saved by its own canvas, never shown or kept by pyplot."""
    from matplotlib.figure import Figure

    return Figure(**kwargs)


def _subplots(nrows=1, ncols=1, figsize=(6.4, 4.0), **kwargs):
    fig = _figure(figsize=figsize)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def _frequency_panels(r, names, title):
    f = r.omega / (2 * np.pi)
    fig, axes = _subplots(3, 1, figsize=(6.4, 8.0), sharex=True)
    for ax, (output, label) in zip(axes, PANELS):
        for name in names:
            ax.loglog(f, np.abs(r.responses[name][output]), **STYLE[name])
        ax.set_ylabel(label)
    axes[-1].set_xlabel("frequency [Hz]")
    axes[0].legend(loc="lower left")
    axes[0].set_title(title)
    return fig


def write_figures(r, out: Path) -> list:
    """Write every figure of FIGURES into ``out``; returns their paths."""
    import matplotlib

    with matplotlib.rc_context(RC):
        return _write_figures(r, Path(out))


def _write_figures(r, out: Path) -> list:
    paths = []

    def save(fig, name):
        path = out / name
        fig.savefig(path)
        paths.append(path)

    # Figure 2
    fig, ax = _subplots(figsize=(6.4, 4.0))
    for kind, style, offset in (("passive", STYLE["passive_absorber"], (-95, -28)),
                                ("active", STYLE["active_absorber"], (12, -28))):
        J = r.sweeps[kind].J
        ax.plot(r.xi, J, **style)
        x = r.xi_opt[kind]
        j = r.J[f"{kind}_absorber"]
        ax.plot([x], [j], "o", color=style["color"])
        ax.annotate(f"ξ_opt = {x:.3f}", (x, j), textcoords="offset points", xytext=offset,
                    color=style["color"], arrowprops=dict(arrowstyle="-", color=style["color"], lw=0.6))
    ax.axhline(r.J["conventional"], **STYLE["conventional"])
    low = min(r.J.values())
    ax.set_ylim(bottom=low * 0.6)
    ax.set_xlabel("damping ratio ξ = c / (2 √(ms k))")
    ax.set_ylabel("J per unit road-velocity intensity [s⁻³]")
    ax.set_title("Figure 2: J(ξ), stated weights (ρ1 = 5e4, ρ2 = 5e3)")
    ax.legend()
    save(fig, FIGURES[0])

    # Figure 3
    save(_frequency_panels(r, ("conventional", "passive_absorber", "active_absorber"),
                           "Figure 3: frequency response per unit road velocity h'"), FIGURES[1])

    # Figure 4
    fig, ax = _subplots(figsize=(6.4, 4.6))
    sw = np.sqrt(r.W)
    for kind, style, dy in (("passive", STYLE["passive_absorber"], 8), ("active", STYLE["active_absorber"], -14)):
        s = r.sweeps[kind]
        tyre = s.rms["tyre_deflection"] * sw * 1e3
        acc = s.rms["sprung_acceleration"] * sw
        ax.plot(tyre, acc, **style)
        i = int(np.argmin(np.abs(r.xi - r.xi_opt[kind])))
        ax.plot([tyre[i]], [acc[i]], "o", color=style["color"])
        ax.annotate(f"{kind} ξ_opt {r.xi_opt[kind]:.2f}", (tyre[i], acc[i]), textcoords="offset points",
                    xytext=(6, dy), color=style["color"])
        for label, k in (("comfort", np.argmin(acc)), ("handling", np.argmin(tyre))):
            ax.plot([tyre[k]], [acc[k]], "s", mfc="none", color=style["color"])
            ax.annotate(f"{label} ξ {r.xi[k]:.2f}", (tyre[k], acc[k]), textcoords="offset points",
                        xytext=(6, dy), color=style["color"], fontsize=8)
    ax.set_xlabel("r.m.s. tyre deflection [mm]")
    ax.set_ylabel("r.m.s. sprung-mass acceleration [m/s²]")
    ax.set_title("Figure 4: comfort vs handling over ξ (class C road, 25 m/s)")
    ax.legend(loc="upper right")
    save(fig, FIGURES[2])

    # Figure 5
    conv, act = r.simulation["conventional"], r.simulation["active_absorber"]
    t = conv.t
    fig, axes = _subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    for ax, (output, label, scale) in zip(axes, (("sprung_acceleration", "acceleration [m/s²]", 1.0),
                                                 ("tyre_deflection", "tyre deflection [mm]", 1e3))):
        ax.plot(t, conv.outputs[output][0] * scale, color="0.6", linewidth=1.8, label="conventional suspension")
        ax.plot(t, act.outputs[output][0] * scale, color="black", linewidth=0.8, label="active absorber")
        ax.set_ylabel(label)
    axes[0].legend(loc="upper right")
    axes[0].set_title("Figure 5: white-noise road velocity, class C, 25 m/s, 250 m")
    axes[-1].set_xlabel("time [s]")
    save(fig, FIGURES[3])

    # Figure 6
    fig, axes = _subplots(2, 1, figsize=(6.4, 5.6), sharex=True)
    axes[0].plot(t, act.outputs["absorber_stroke"][0] * 100, color="black", linewidth=0.8)
    axes[0].set_ylabel("absorber stroke x5 [cm]")
    P = act.outputs["actuator_force"][0] * act.outputs["actuator_velocity"][0]
    axes[1].plot(t, P, color="black", linewidth=0.8)
    axes[1].set_ylabel("power P = u (x6 − x2) [W]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title("Figure 6: active absorber stroke and mechanical power")
    save(fig, FIGURES[4])

    # Figure 8
    save(_frequency_panels(r, ("conventional", "active_suspension", "active_absorber"),
                           "Figure 8: active suspension vs active absorber, per unit h'"), FIGURES[5])

    # Figure 9
    fig, ax = _subplots(figsize=(6.4, 4.0))
    f = r.omega / (2 * np.pi)
    for name in ("active_suspension", "active_absorber"):
        ax.loglog(f, np.abs(r.responses[name]["actuator_force"]), **STYLE[name])
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("control force u [N per m/s]")
    ax.set_title("Figure 9: control force per unit road velocity h'")
    ax.legend()
    save(fig, FIGURES[6])
    return paths


def write_comparison_figure(results: list, out: Path) -> Path:
    """r.m.s. acceleration against r.m.s. tyre deflection over xi, one curve a layout; the file's path."""
    import matplotlib

    with matplotlib.rc_context(RC):
        return _write_comparison_figure(results, Path(out))


def _quarter_accelerations(r) -> tuple:
    """``(body, driver)``: the outputs of the quarter-car table's acceleration columns, by role.

    The body's is the first comfort acceleration (m/s^2, the outputs' order),
    the driver's the last one when there are several (a seat on the body:
    the driver's acceleration follows the body's); None where there is none.
    """
    comfort = [o for o in r.rms if r.roles.get(o) == "comfort" and o in r.a_w] or \
        [o for o in r.rms if r.roles.get(o) == "comfort"]
    body = comfort[0] if comfort else None
    return body, (comfort[-1] if len(comfort) > 1 else None)


def _write_comparison_figure(results: list, out: Path) -> Path:
    fig, ax = _subplots(figsize=(7.2, 5.2))
    markers = "os^vDP*Xh<>"
    skipped = []
    results = [r for r in results if hasattr(r, "xi")]  # the quarter-car layouts (the cars: write_cars_figure)
    if not results:
        ax.text(0.5, 0.5, "no quarter-car layout in this comparison (see compare_cars.png)",
                transform=ax.transAxes, ha="center")
    for i, r in enumerate(results):
        tyre_output = next((o for o in r.rms if r.roles.get(o) == "road_holding"), None)
        acc_output = _quarter_accelerations(r)[0]
        if tyre_output is None or acc_output is None:
            skipped.append(r.label)  # a model without these roles has no place on these axes
            continue
        tyre = r.rms[tyre_output] * 1e3
        acc = r.rms[acc_output]
        marker = markers[i % len(markers)]
        if r.xi.size == 1:  # one design at given values: a point, no curve
            ax.plot(tyre, acc, marker, markersize=8, mfc="none", mew=1.6, label=r.label)
            continue
        line, = ax.plot(tyre, acc, linestyle="--" if r.model == "conventional" else "-",
                        linewidth=1.3, label=f"{r.label} (ξ_opt {r.xi_opt:.2f})")
        j = int(np.argmin(np.abs(r.xi - r.xi_opt)))
        ax.plot([tyre[j]], [acc[j]], marker, color=line.get_color(), markersize=7)
    if skipped:
        ax.text(0.01, 0.01, "not shown (no comfort or road_holding output): " + ", ".join(skipped),
                transform=ax.transAxes, fontsize=7, va="bottom")
    ax.set_xlabel("r.m.s. tyre deflection (road_holding output) [mm]")
    ax.set_ylabel("r.m.s. body acceleration (comfort output) [m/s²]")
    given = any(r.xi.size == 1 for r in results)
    ax.set_title("Layouts on equal terms, ξ from 0.05 to 1.5 (markers: least J)\nclass C road at 25 m/s, "
                 "the paper's weights; absorbers add ms/20"
                 + ("\nopen markers: single designs at the values given (--values)" if given else ""))
    ax.set_xlim(left=max(0.0, ax.get_xlim()[0]))
    if results:
        ax.legend(fontsize=7, loc="upper right")
    path = out / COMPARISON_FIGURE
    fig.savefig(path)
    return path


# Panels of the cars' figure: (title, [(car_table key, bar label)], scale to the unit of the title).
_CAR_PANELS = (
    ("comfort [m/s²]", (("rms_heave_acceleration", "heave r.m.s."), ("rms_seat_acceleration", "seat r.m.s."),
                        ("aw_seat_acceleration", "seat a_w (ISO 2631 Wk)")), 1.0),
    ("rotation [rad/s²]", (("rms_pitch_acceleration", "pitch r.m.s."), ("rms_roll_acceleration", "roll r.m.s.")),
     1.0),
    ("tyre deflection [mm]", (("rms_tyre_front", "front"), ("rms_tyre_rear", "rear")), 1e3),
    ("suspension stroke [mm]", (("rms_stroke_front", "front"), ("rms_stroke_rear", "rear")), 1e3),
)


def write_cars_figure(rows: list, out: Path) -> Path:
    """The section "half and full cars": r.m.s. and a_w of every car design as bars; the file's path.

    ``rows`` are the rows of :func:`~avabsorber.apps.compare.car_table`, one
    group of bars each (front and rear: the larger of left and right); one
    panel a quantity (comfort, rotation, tyre deflection, stroke).  Without
    rows the figure says so.
    """
    import matplotlib

    with matplotlib.rc_context(RC | {"savefig.bbox": "standard"}):  # fixed margins: a tight box costs time
        return _write_cars_figure(rows, Path(out))


def _write_cars_figure(rows: list, out: Path) -> Path:
    path = out / CARS_FIGURE
    if not rows:  # a message, not four empty panels under it
        fig = _figure(figsize=(7.2, 2.0))
        fig.text(0.5, 0.5, "no half or full car in this comparison (see compare_layouts.png)", ha="center",
                 va="center")
        fig.savefig(path)
        return path
    height = 1.6 + 0.32 * max(len(rows), 4) * 2
    fig = _figure(figsize=(11.0, height))
    fig.subplots_adjust(left=0.27, right=0.98, bottom=1.0 / height, top=1 - 0.9 / height, wspace=0.08,
                        hspace=0.5)
    axes = fig.subplots(2, 2, sharey=True)
    y = np.arange(len(rows))[::-1]
    for ax, (title, bars, scale) in zip(axes.flat, _CAR_PANELS):
        width = 0.8 / len(bars)
        for k, (key, label) in enumerate(bars):
            values = np.array([row[key] for row in rows], dtype=float) * scale
            ax.barh(y + (len(bars) - 1 - 2 * k) * width / 2, np.nan_to_num(values), height=width, label=label)
        ax.set_title(title)
        ax.grid(axis="y", visible=False)
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=len(bars), frameon=False)
    for ax in axes[:, 0]:
        ax.set_yticks(y, [row["layout"] for row in rows], fontsize=8)
    fig.suptitle("Half and full cars on the comparison's road, wheelbase delay, independent left and right "
                 "tracks (exact)\nfront and rear: the larger of left and right; roll: full car only", fontsize=10)
    fig.savefig(path)
    return path


_UNIT_TEX = {"m/s^2": "m/s²", "m^2": "m²"}


def _unit(unit: str) -> str:
    return _UNIT_TEX.get(unit, unit)


def _squared(unit: str) -> str:
    return f"{unit}²" if unit.isalpha() else f"({unit})²"


def write_model_figure(response, out: Path, name: str, where: str = "") -> Path:
    """``avabsorber plot``: |H| per unit road velocity (left) and the road PSD (right), one row an output.

    ``where`` says where the parameter values came from (shown under the title).
    """
    import matplotlib

    # fixed margins, no tight bounding box: laying out a grid of log axes costs seconds otherwise
    with matplotlib.rc_context(RC | {"savefig.bbox": "standard"}):
        return _write_model_figure(response, Path(out) / name, where)


def _write_model_figure(r, path: Path, where: str) -> Path:
    from matplotlib.figure import Figure

    n = len(r.outputs)
    height = 1.9 * n + 1.3
    fig = Figure(figsize=(9.0, height))
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.55 / height, top=1 - 0.95 / height, wspace=0.3, hspace=0.12)
    axes = fig.subplots(n, 2, sharex=True, squeeze=False)
    for row, (output, unit) in enumerate(zip(r.outputs, r.units)):
        u = _unit(unit)
        left, right = axes[row]
        left.loglog(r.f, np.abs(r.H[output]), color="black", linewidth=1.3)
        left.set_ylabel(f"{output.replace('_', ' ')}\n|H| [{u} per m/s]")
        right.loglog(r.f, r.psd[output], color="black", linewidth=1.3)
        right.set_ylabel(f"PSD [{_squared(u)}/Hz]")
        right.text(0.98, 0.94, f"r.m.s. {r.rms[output]:.4g} {u}", transform=right.transAxes, ha="right",
                   va="top", fontsize=8, bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].set_title("frequency response per unit road velocity h'")
    W = "ISO 8608" if r.intensity == "iso" else "the paper's 2π Gr V"
    axes[0, 1].set_title(f"one-sided PSD, class {r.road_class} road at {r.speed:g} m/s")
    kind = {"passive": "passive (u = 0)", "lqr": "LQR (the model's weights)",
            "shaped": "frequency-shaped LQR (the model's weights, Wk)"}[r.control]
    fig.suptitle(f"{r.model}, {kind}; road intensity W = {r.W:.3g} m²/s ({W})" + (f"\n{where}" if where else ""),
                 fontsize=10)
    fig.savefig(path)
    return path


# Event marks of a nonlinear run: what the surface is (by the element's kind or the actuator's limit).
_EVENT_STYLE = {"stop": dict(color="tab:red", label="stop contact"),
                "contact": dict(color="tab:blue", label="lift-off"),
                "limit": dict(color="tab:orange", label="force at its limit (semi-active: clipped)")}


def write_simulation_figure(run, out: Path, name: str, title: str = "", units: dict | None = None) -> Path:
    """``avabsorber simulate``: the time histories of one nonlinear run with its events marked.

    Panels: the comfort acceleration, the travel outputs (with their stops'
    gaps where the run has them), every contact's load (zero: lift-off),
    every actuator's force and command; shaded spans where a stop touches,
    a tyre is off the road or a force is at its limit (from the located
    events).  ``units`` {output: unit} labels the axes.
    """
    import matplotlib

    with matplotlib.rc_context(RC):
        return _write_simulation_figure(run, Path(out) / name, title, units or {})


def _spans(run, surface: str) -> list:
    """[(t_enter, t_leave)] of one surface of a run of one design, from its located crossings."""
    _, times, dirs = run.events[surface]
    t0, t1 = float(run.t[0]), float(run.t[-1])
    spans, since = [], t0 if bool(np.asarray(run.engaged_at_start[surface])) else None
    for t, s in sorted(zip(times.tolist(), dirs.tolist())):
        if s > 0:
            since = t
        elif since is not None:
            spans.append((since, t))
            since = None
    if since is not None:
        spans.append((since, t1))
    return spans


def _write_simulation_figure(run, path: Path, title: str, units: dict) -> Path:
    comfort = [n for n in run.outputs if run.roles.get(n) == "comfort"][:1]
    travel = [n for n in run.outputs if run.roles.get(n) == "travel"]
    contacts = [j for j, k in enumerate(run.kinds) if k == "contact"]
    panels = [("acc", comfort)] + [("travel", [n]) for n in travel] + [("load", contacts)] * bool(contacts) + [
        ("force", list(range(len(run.actuators))))] * bool(run.actuators)
    fig, axes = _subplots(len(panels), 1, figsize=(8.0, 1.7 * len(panels) + 0.8), sharex=True, squeeze=False)
    axes = axes[:, 0]
    t = run.t
    for ax, (kind, what) in zip(axes, panels):
        if kind in ("acc", "travel"):
            for n in what:
                ax.plot(t, run.outputs[n], color="black", linewidth=1.1, label=n.replace("_", " "))
            label = what[0].replace("_", " ") if what else ""
            unit = units.get(what[0]) if what else None
            ax.set_ylabel(f"{label}\n[{_unit(unit)}]" if unit else label, fontsize=8)
        elif kind == "load":
            for j in what:
                ax.plot(t, run.element_force[:, j] / 1e3, linewidth=1.1, label=f"{run.elements[j]} load")
            ax.axhline(0.0, color="tab:blue", linewidth=0.8, linestyle=":")
            ax.set_ylabel("contact load [kN]", fontsize=8)
        else:
            for i in what:
                a = run.actuators[i]
                ax.plot(t, run.command[:, i], color="0.6", linewidth=0.9, label=f"{a} command")
                ax.plot(t, run.force[:, i], color="black", linewidth=1.1, label=f"{a} applied")
                if a in run.limits:
                    F = float(np.asarray(run.limits[a]))
                    for s in (-1, 1):
                        ax.axhline(s * F, color="tab:orange", linewidth=0.8, linestyle=":")
            ax.set_ylabel("actuator force [N]", fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
    marked = set()
    for surface in run.events:
        element = surface if surface in run.elements else None
        kind = run.kinds[run.elements.index(element)] if element else ("limit" if surface.endswith("_limit") else None)
        if kind not in _EVENT_STYLE:
            continue
        style = _EVENT_STYLE[kind]
        for a, b in _spans(run, surface):
            for ax in axes:
                ax.axvspan(a, b, color=style["color"], alpha=0.15, linewidth=0,
                           label=None if kind in marked or ax is not axes[0] else style["label"])
            marked.add(kind)
    if marked:
        axes[0].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path)
    return path
