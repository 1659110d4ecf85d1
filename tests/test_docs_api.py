"""The documentation's API pages (docs/apigen.py): every public name has a place, each is described once."""

import importlib
import re
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
pytest.importorskip("sphinx")  # the docs extra; the README's test command installs it
sys.path.insert(0, str(DOCS))
import apigen  # noqa: E402


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    folder = tmp_path_factory.mktemp("api")
    # the runtime's packages (the symbolic side and the generated models, whose pages are written by the same
    # code, cost SymPy's import and the models' compilation: the documentation build covers them)
    modules = apigen.write_pages(folder, ("avabsorber",))
    return modules, {p.stem: p.read_text(encoding="utf-8") for p in folder.glob("*.rst")}


def test_every_name_of_every_public_module_is_described_or_linked(pages):
    modules, text = pages
    for m in modules:
        module = importlib.import_module(m)
        for name in getattr(module, "__all__", ()):
            page = text[m]
            assert (f":: {m}.{name}\n" in page or f":: {name}\n" in page
                    or re.search(rf":py:\w+:`{re.escape(name)} <", page)), f"{m}.{name} is not on its page"


def test_each_function_and_class_is_described_exactly_once(pages):
    _, text = pages
    described = re.findall(r"^\.\. auto(?:function|class|exception):: (\S+)$", "\n".join(text.values()), re.M)
    assert len(described) == len(set(described))
    objects = {}
    for path in described:
        module, name = path.rsplit(".", 1)
        objects.setdefault(id(getattr(importlib.import_module(module), name)), []).append(path)
    assert [p for p in objects.values() if len(p) > 1] == []


def test_every_re_export_links_to_where_its_object_is_described(pages):
    modules, _ = pages
    for alias, home in apigen.aliases(modules).items():
        a_module, a_name = alias.rsplit(".", 1)
        h_module, h_name = home.rsplit(".", 1)
        obj = getattr(importlib.import_module(a_module), a_name, None) or importlib.import_module(alias)
        target = importlib.import_module(home) if a_name != h_name and home in sys.modules else None
        assert obj is (target or getattr(importlib.import_module(h_module), h_name, None) or importlib.import_module(home))


@pytest.mark.parametrize("text, expected", [
    ("A : ndarray, shape (*S, 6, 6)", "A : ndarray, shape ``(*S, 6, 6)``"),
    ("u : ndarray, shape (T, *S, R, c)", "u : ndarray, shape ``(T, *S, R, c)``"),
    ("G_y(f) = 2 W |H(j 2 pi f)|^2 [unit]", "G_y(f) = 2 W ``|H(j 2 pi f)|^2`` [unit]"),
    ("already ``(*S, n)`` and :func:`f`", "already ``(*S, n)`` and :func:`f`"),
    ("(power u*(x6 - x2)) and a | b", "(power u*(x6 - x2)) and a | b"),
])
def test_plain_text_notation_becomes_literal_outside_literals_only(text, expected):
    assert apigen.literal_notation(text) == expected
