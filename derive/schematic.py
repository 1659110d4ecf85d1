"""A schematic drawing of a layout: bodies, roads, massless nodes and the elements between them.

The picture is read from a :class:`~avabsorber.derive.layout.Layout` alone, so it
cannot disagree with the model that ``avabsorber derive`` generates from the same
layout.  Heights follow the tree of bodies (a road at the bottom, each body one
level above the highest part it hangs from); a rigid body is a bar whose points sit
at their lever arms' signs (forward to the right; a lateral arm shifts a point a
little, so the left and right corners of a full car stand apart); elements joining
the same two parts are drawn side by side.  Symbols: a zigzag spring, a dashpot
damper, a flywheel box for an inerter and an arrowed box for an actuator.  The limits
(stops, unilateral tyres, ...) are not drawn: :func:`draw_layout` draws the linear
layout.

The figure is a matplotlib ``Figure`` of its own (no pyplot state).
"""

from __future__ import annotations


import numpy as np

from .layout import Actuator, Damper, Inerter, Layout, RigidBody, Spring, owner

__all__ = ["draw_layout", "layout_figure"]

_LEVEL = 2.0  # vertical distance between levels
_BOX = (1.3, 0.6)  # width and height of a point-mass body
_SIDE = 1.7  # horizontal distance between the bodies hanging side by side from one part
_ARM = 2.2  # horizontal distance of a wheelbase lever arm from the centre of mass
_INK = "0.15"


def _arm_sign(arm: str) -> int:
    return 0 if not arm else (-1 if arm.startswith("-") else 1)


def _geometry(layout: Layout) -> dict:
    """Each part's centre and half sizes: ``name -> (x, y, half_width, half_height)``.

    Parts are the roads, the bodies, the rigid bodies' points (``"body.point"``) and the massless nodes.
    """
    parents = layout.parent_nodes()
    roads = [r.name for r in layout.roads]
    level: dict = {r: 0 for r in roads}

    def depth(name: str) -> int:
        if name not in level:
            level[name] = 1 + max((depth(p) for p in parents.get(name, ())), default=0)
        return level[name]

    for b in layout.hanging():
        depth(b.name)
    # Wheelbase arms (the roads' positions) get the full arm; other arms (a seat) a shorter one.
    wheelbase = {r.position.lstrip("-") for r in layout.roads if r.position}
    point_x: dict = {}
    for b in layout.bodies:
        if isinstance(b, RigidBody):
            for p in b.points:
                scale = _ARM if p.x.lstrip("-") in wheelbase else 0.6 * _ARM
                point_x[f"{b.name}.{p.name}"] = scale * _arm_sign(p.x) + 0.9 * _arm_sign(p.y)
    # The tree, main branch (most descendants) straight up, the others beside it.
    first = layout.parents()
    children: dict = {}
    for b in layout.hanging():
        children.setdefault(first[b.name], []).append(b.name)

    def size(name: str) -> int:
        return 1 + sum(size(c) for c in children.get(name, ()))

    x: dict = {}

    def place(name: str, at: float) -> None:
        x[name] = at
        kids = sorted(children.get(name, ()), key=size, reverse=True)
        for i, kid in enumerate(kids):
            place(kid, at + _SIDE * ((i + 1) // 2) * (1 if i % 2 else -1) if i else at)

    for i, r in enumerate(roads):
        place(r, 3 * _SIDE * i)
    # A part joined to a rigid body's point stands under (or over) that point; a road under what hangs from it.
    for e in layout.elements:
        for near, far in ((e.a, e.b), (e.b, e.a)):
            if far in point_x and "." not in near and owner(near) in x and owner(near) not in point_x:
                if any(b.name == near and not isinstance(b, RigidBody) for b in layout.hanging()):
                    x[near] = point_x[far]
    for r in roads:
        above = [b.name for b in layout.hanging() if r in parents[b.name] and not isinstance(b, RigidBody)]
        if above:
            x[r] = float(np.mean([x[a] for a in above]))
    out: dict = {}
    for b in layout.bodies:
        y = _LEVEL * level[b.name]
        if isinstance(b, RigidBody):
            xs = list(point_x[f"{b.name}.{p.name}"] for p in b.points) or [0.0]
            lo, hi = min(xs + [0.0]) - 0.5, max(xs + [0.0]) + 0.5
            out[b.name] = ((lo + hi) / 2, y, (hi - lo) / 2, _BOX[1] / 2)
            for p in b.points:
                out[f"{b.name}.{p.name}"] = (point_x[f"{b.name}.{p.name}"], y, 0.0, _BOX[1] / 2)
        else:
            out[b.name] = (x[b.name], y, _BOX[0] / 2, _BOX[1] / 2)
    for r in roads:
        out[r] = (x[r], 0.0, _BOX[0] / 2, 0.0)
    # Massless nodes without a position state hang nowhere: between the parts they join, beside the line.
    for n in layout.nodes:
        if n.name in out:
            continue
        ends = [owner(o) for e in layout.elements for o in (e.a, e.b) if n.name in (owner(e.a), owner(e.b))]
        ends = [o for o in ends if o != n.name and o in out]
        ys = [out[o][1] for o in ends] or [_LEVEL]
        xs = [out[o][0] for o in ends] or [0.0]
        out[n.name] = (float(np.mean(xs)) + 0.5, float(np.mean(ys)), 0.0, 0.0)
    for n in layout.nodes:  # a positioned node took its level above; set its place like the nodes'
        if n.name in level and n.name not in {b.name for b in layout.bodies}:
            ends = [owner(o) for e in layout.elements for o in (e.a, e.b) if n.name in (owner(e.a), owner(e.b))]
            xs = [out[o][0] for o in ends if o != n.name and o in out] or [0.0]
            out[n.name] = (float(np.mean(xs)) + 0.45, _LEVEL * level[n.name], 0.0, 0.0)
    return out


def _spring(ax, x: float, y0: float, y1: float) -> None:
    t = np.linspace(0.0, 1.0, 15)
    zig = np.zeros_like(t)
    zig[2:-2] = 0.16 * np.where(np.arange(len(t))[2:-2] % 2, 1.0, -1.0)
    ax.plot(x + zig, y0 + (y1 - y0) * t, color=_INK, lw=1.1)


def _damper(ax, x: float, y0: float, y1: float) -> None:
    lo, hi = sorted((y0, y1))
    m = (lo + hi) / 2
    w = 0.17
    ax.plot([x, x], [lo, m - 0.18], color=_INK, lw=1.1)
    ax.plot([x - w, x - w, x + w, x + w], [m + 0.22, m - 0.18, m - 0.18, m + 0.22], color=_INK, lw=1.1)
    ax.plot([x - 0.7 * w, x + 0.7 * w], [m + 0.02, m + 0.02], color=_INK, lw=2.0)
    ax.plot([x, x], [m + 0.02, hi], color=_INK, lw=1.1)


def _inerter(ax, x: float, y0: float, y1: float) -> None:
    lo, hi = sorted((y0, y1))
    m = (lo + hi) / 2
    w, h = 0.17, 0.2
    ax.plot([x, x], [lo, m - h], color=_INK, lw=1.1)
    ax.plot([x, x], [m + h, hi], color=_INK, lw=1.1)
    ax.plot([x - w, x + w, x + w, x - w, x - w], [m - h, m - h, m + h, m + h, m - h], color=_INK, lw=1.1)
    ax.plot([x - w, x + w], [m - h, m + h], color=_INK, lw=0.8)
    ax.plot([x - w, x + w], [m + h, m - h], color=_INK, lw=0.8)


def _actuator(ax, x: float, y0: float, y1: float) -> None:
    lo, hi = sorted((y0, y1))
    m = (lo + hi) / 2
    w, h = 0.17, 0.24
    ax.plot([x, x], [lo, m - h], color="tab:red", lw=1.1)
    ax.plot([x, x], [m + h, hi], color="tab:red", lw=1.1)
    ax.add_patch(_rectangle((x - w, m - h), 2 * w, 2 * h, "white", "tab:red"))
    ax.annotate("", xy=(x, m + h * 0.9), xytext=(x, m - h * 0.9),
                arrowprops=dict(arrowstyle="<->", color="tab:red", lw=0.9))


def _rectangle(xy: tuple, w: float, h: float, face: str, edge: str = _INK):
    from matplotlib.patches import Rectangle

    return Rectangle(xy, w, h, facecolor=face, edgecolor=edge, lw=1.2, zorder=3)


_SYMBOL = {Spring: _spring, Damper: _damper, Inerter: _inerter, Actuator: _actuator}


def _anchor(geo: dict, name: str, x: float, toward: float) -> tuple:
    """Where an element at ``x`` meets part ``name``: on its edge facing ``toward``, and the edge's nearest x."""
    cx, cy, hw, hh = geo[name]
    y = cy + (hh if toward > cy else -hh)
    base = owner(name)
    if "." not in name and hw > 0:
        return y, float(np.clip(x, cx - hw, cx + hw))
    if "." in name:  # a rigid body's point: along its bar
        bx, _, bw, _ = geo[base]
        return y, float(np.clip(x, bx - bw, bx + bw)) if abs(x - cx) > 1e-9 else cx
    return y, cx


def draw_layout(layout: Layout, ax=None):
    """Draw ``layout`` as a schematic on the matplotlib axes ``ax`` (a new figure's when None).

    Parameters
    ----------
    layout : Layout
        A validated layout (:class:`~avabsorber.derive.layout.Layout`).
    ax : matplotlib.axes.Axes, optional
        The axes to draw on; without one, a new ``Figure`` (not pyplot's) sized to the layout.

    Returns
    -------
    matplotlib.axes.Axes
        The axes drawn on, with equal aspect and no frame.
    """
    if not isinstance(layout, Layout):
        raise TypeError(f"draw_layout: layout must be an avabsorber.derive.layout.Layout, got {type(layout).__name__}")
    geo = _geometry(layout)
    if ax is None:
        ax = layout_figure(layout).axes[0]
    pairs: dict = {}
    for e in layout.elements:
        pairs.setdefault(frozenset((e.a, e.b)), []).append(e)
    for group in pairs.values():
        for i, e in enumerate(group):
            a, b = (e.a, e.b) if geo[e.a][1] >= geo[e.b][1] else (e.b, e.a)  # a above b
            upper_x, lower_x = geo[a][0], geo[b][0]
            # the element stands under the upper part unless the lower one is a point (a rigid body's corner)
            nodes = [n.name for n in layout.nodes if n.name in (a, b)]
            x0 = (geo[nodes[0]][0] if nodes else lower_x if "." in b or (geo[a][2] > _BOX[0] and "." not in a)
                  else upper_x)
            x = x0 + 0.42 * (i - (len(group) - 1) / 2)
            ya, xa = _anchor(geo, a, x, geo[b][1])
            yb, xb = _anchor(geo, b, x, geo[a][1])
            for y_edge, x_edge in ((ya, xa), (yb, xb)):
                if abs(x_edge - x) > 1e-9:  # an arm along the part's edge out to the element
                    ax.plot([x_edge, x], [y_edge, y_edge], color=_INK, lw=1.1)
            _SYMBOL[type(e)](ax, x, yb, ya)
            ax.text(x + 0.2, (ya + yb) / 2, e.name, fontsize=7, color="0.3", ha="left", va="center")
    for bd in layout.bodies:
        cx, cy, hw, hh = geo[bd.name]
        face = "#dfe8f3" if isinstance(bd, RigidBody) else "#eef2f7"
        ax.add_patch(_rectangle((cx - hw, cy - hh), 2 * hw, 2 * hh, face))
        masses = ", ".join(s for s in (bd.mass, getattr(bd, "pitch_inertia", ""), getattr(bd, "roll_inertia", ""))
                           if s)
        ax.text(cx, cy, f"{bd.name}  ({masses})", ha="center", va="center", fontsize=8, zorder=4)
        for p in getattr(bd, "points", ()):
            px, py, _, _ = geo[f"{bd.name}.{p.name}"]
            ax.plot([px], [py - hh], "o", ms=3, color=_INK, zorder=5)
            ax.text(px, py + hh + 0.08, p.name, ha="center", va="bottom", fontsize=6.5, color="0.35")
    for r in layout.roads:
        cx, cy, hw, _ = geo[r.name]
        ax.plot([cx - hw, cx + hw], [cy, cy], color=_INK, lw=1.6)
        for h in np.linspace(cx - hw, cx + hw, 8):
            ax.plot([h, h - 0.15], [cy, cy - 0.15], color=_INK, lw=0.7)
        ax.text(cx, cy - 0.3, f"{r.name} ({r.elevation})", ha="center", va="top", fontsize=7)
    for n in layout.nodes:
        cx, cy, _, _ = geo[n.name]
        ax.plot([cx], [cy], "o", ms=5, mfc="white", mec=_INK, zorder=5)
        ax.text(cx + 0.12, cy + 0.12, n.name, fontsize=7)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(layout.name, fontsize=10)
    ax.autoscale_view()
    return ax


def layout_figure(layout: Layout, dpi: float = 100.0):
    """A new matplotlib ``Figure`` sized to ``layout``, with one empty axes for :func:`draw_layout`.

    Parameters
    ----------
    layout : Layout
        The layout to be drawn.
    dpi : float
        Dots per inch of the figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (its axes: ``figure.axes[0]``).
    """
    from matplotlib.figure import Figure

    geo = _geometry(layout)
    xs = [g[0] - g[2] for g in geo.values()] + [g[0] + g[2] for g in geo.values()]
    ys = [g[1] for g in geo.values()]
    width = max(xs) - min(xs) + 2.0
    height = max(ys) - min(ys) + 2.0
    fig = Figure(figsize=(min(10.0, 0.75 * width + 1.0), min(8.0, 0.75 * height + 0.6)), dpi=dpi)
    fig.add_subplot(1, 1, 1)
    return fig
