"""The tracer (rne.codegen.trace): constants folded, operands shared."""

import re

import rne
from conftest import CALLS
from rne.codegen import cache
from rne.codegen.trace import Graph


def test_constants_are_folded():
    m = rne.models.planar3()
    store = cache.of(m)
    src = store.get("gravity").source()
    assert " v0" not in src and " a0" not in src          # qd = qdd = 0: no velocity terms
    assert "9.81" in src and "g0" not in src                # gravity folded
    assert store.get("rnea").ops < 120                      # planar: z-axis joints, zero twists
    assert store.get("gravity").ops < 0.7 * store.get("rnea").ops
    puma = cache.of(rne.models.puma560())
    for kind in CALLS:
        s = puma.get(kind).source()
        assert not re.search(r"(?<![0-9.e])[01]\.0 \*|\* [01]\.0(?![0-9e])|[-+] 0\.0(?![0-9e])", s), kind


def test_tracer_folds_and_shares():
    g = Graph()
    x, y = g.input("q", 2)
    assert 0.0 * x == 0.0 and 1.0 * x is x and (x + 0.0) is x
    neg = -x
    assert neg.sign == -1 and (-neg).sign == 1 and ((-1.0) * x).index == x.index   # -(-x) is +x
    a, b = x * y, y * x
    assert a.index == b.index                                   # commutative operands sorted: shared
    d = x - y
    e = -(y - x)
    assert d.index == e.index and d.sign == e.sign             # one node for x - y and -(y - x)
    off = (x + 1.0) + 2.0                                      # constant offsets gathered
    assert g.nodes[off.index][0] == "offset" and g.nodes[off.index][1][0].index == x.index
    assert g.nodes[off.index][1][1] == 3.0
    n = len(g.nodes)
    assert (x * y).index == a.index and len(g.nodes) == n      # repeated: no new node
    q = x / 4.0                                                # a power of two: x / 4 = 0.25 x exactly
    assert g.nodes[q.index] == ("scale", (0.25, g.nodes[q.index][1][1])) and g.nodes[q.index][1][1].index == x.index
    assert g.nodes[(x / 3.0).index][0] == "div"
