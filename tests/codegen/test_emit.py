"""The emitter (rne.codegen.emit): its targets agree, dead code is left out."""

import math

import numpy as np
import pytest

import rne
from conftest import random_links, rel_err as rel
from rne.codegen import emit
from rne.codegen.kernels import Kernel
from rne.codegen.trace import Graph
from rne.numbers import Singular


def test_emitted_targets_agree():
    """The Python-float, NumPy-row and numba-body emissions of one graph compute the same."""
    m = rne.models.puma560()
    kern = Kernel(m.constants, "fd")
    rng = np.random.default_rng(1)
    q, qd, tau = rng.normal(size=(3, 6))
    one = np.array(kern.single(q.tolist(), qd.tolist(), tau.tolist()))
    rows = np.array([np.broadcast_to(r, (2,)) for r in kern.batch(*(np.stack([a, a], 1) for a in (q, qd, tau)))])
    ns = {"cos": math.cos, "sin": math.sin}
    exec(kern.source("numba"), ns)                             # the compiled tier's body, run as plain Python
    out = np.empty(6)
    assert ns["kernel"](q, qd, tau, out) is True
    np.testing.assert_array_equal(rows[:, 0], one)
    np.testing.assert_array_equal(rows[:, 1], one)
    assert rel(out, one) < 1e-15


def test_numba_target_reports_a_vanishing_pivot():
    m = rne.Model.from_mdh([rne.Link(a=0.0, mass=1.0, com=(0.5, 0, 0)), rne.Link(a=1.0)])
    ns = {"cos": math.cos, "sin": math.sin}
    exec(Kernel(m.constants, "fd").source("numba"), ns)
    assert ns["kernel"](np.zeros(2), np.zeros(2), np.zeros(2), np.empty(2)) is False
    with pytest.raises(Singular):
        Kernel(m.constants, "fd").single([0.0, 0.0], [0.0, 0.0], [0.0, 0.0])


def test_live_ops_counts_only_what_the_outputs_need():
    g = Graph()
    x, y = g.input("q", 2)
    dead = x * y * 3.0                                           # noqa: F841
    out = [x + y]
    assert emit.live_ops(g, out) == 1
    src = emit.emit(g, out, ["q"], emit.PYTHON)
    assert "*" not in src


def test_the_operation_table_is_what_the_tracer_records():
    """Every operation the kernels and a simulation step record is a row of rne.codegen.ops.OPS with its arity,
    and every row is recorded by one of them."""
    from rne.algorithms import KINDS
    from rne.codegen.ops import OPS
    from rne.simulation.steps import trace_step

    m = rne.Model.from_mdh(random_links(np.random.default_rng(0), 3, friction=True))
    graphs = [Kernel(m.constants, kind).graph for kind in KINDS] + [trace_step(m.constants, "rk4", "callback")[0]]
    seen = set()
    for g in graphs:
        for op, args in g.nodes:
            arity = OPS[op].arity
            assert len(args) == arity if arity is not None else len(args) >= 1, (op, args)
            seen.add(op)
    assert seen == set(OPS)
