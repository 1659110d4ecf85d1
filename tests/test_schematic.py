"""The schematic drawing of a layout: every part of every shipped layout appears, bad input is refused."""

import importlib

import pytest

from avabsorber.derive.layout import Body, Layout
from avabsorber.derive.layouts import CATALOGUE
from avabsorber.derive.schematic import draw_layout


def _texts(ax) -> list:
    return [t.get_text() for t in ax.texts]


@pytest.mark.parametrize("name", CATALOGUE)
def test_every_element_body_and_road_is_labelled(name):
    layout = importlib.import_module(f"avabsorber.derive.layouts.{name}").LAYOUT
    ax = draw_layout(layout)
    texts = _texts(ax)
    for e in layout.elements:
        assert e.name in texts, e.name
    for b in layout.bodies:
        assert any(t.startswith(f"{b.name}  (") for t in texts), b.name
    for r in layout.roads:
        assert f"{r.name} ({r.elevation})" in texts
    for n in layout.nodes:
        assert n.name in texts
    assert ax.get_title() == layout.name


def test_bodies_stand_above_what_they_hang_from():
    layout = importlib.import_module("avabsorber.derive.layouts.absorber").LAYOUT
    ax = draw_layout(layout)
    height = {t.get_text().split()[0]: t.get_position()[1] for t in ax.texts if "  (" in t.get_text()}
    assert height["n"] < height["s"] < height["d"]


def test_draw_layout_refuses_what_is_not_a_layout():
    with pytest.raises(TypeError, match="layout must be an avabsorber.derive.layout.Layout, got Body"):
        draw_layout(Body("s", mass="ms", hangs_from="k"))
