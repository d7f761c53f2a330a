"""Generated source holds only what the generator made: no model name, no URDF text, ever runs as code.

A model's name (a URDF's robot name included) is data.  The compiled tier
writes Python modules for numba; these tests give models names built to break
out of any string or docstring they could be pasted into, run every kernel
kind, a step and a loop on both tiers, and check that the payload never ran
(its sentinel file is never written) and that the generated text never holds
the name.  The same numbers under two names share one cache entry.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

import rne
from conftest import every_kind_tree
from rne.codegen import compiled
from rne.codegen.emit import literal


def _payloads(sentinel):
    """Names that end a string or docstring of any quoting, then write ``sentinel``."""
    run = f"open({str(sentinel)!r}, 'w').write('ran')"
    return [
        f'x"""; {run}; """',
        f"x'''; {run}; '''",
        f'x"; {run}; "',
        f"x\n{run}\n",
        f'x\\"""\n{run}\n"""',
        f"x{{cache}}{{key}}{{}} {{0}}\"\"\"\n{run}\n#",
        f'x\r\n"""\r\n{run}\r\n"""',
    ]


def _urdf(name):
    """A two-link URDF whose robot name is ``name`` (escaped as XML, as a file would carry it)."""
    from xml.sax.saxutils import quoteattr

    link = ('<link name="{0}"><inertial><origin xyz="0.1 0 0"/><mass value="{1}"/>'
            '<inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    joint = ('<joint name="{0}" type="revolute"><parent link="{1}"/><child link="{2}"/>'
             '<origin xyz="{3} 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>'
             '</joint>')
    return (f"<robot name={quoteattr(name)}>" + '<link name="base"/>' + link.format("l1", 1.5)
            + link.format("l2", 0.7) + joint.format("j1", "base", "l1", 0.0) + joint.format("j2", "l1", "l2", 0.3)
            + "</robot>")


def _exercise(model):
    """Every public computation of a model at one state and a small batch, and a short simulation."""
    q, qd, qdd = (np.resize(v, model.n) for v in ([0.3, -0.4], [0.5, 0.2], [-0.1, 0.7]))
    Q = np.stack([q, -q, 2 * q])
    out = [rne.rnea(model, q, qd, qdd), rne.rnea(model, Q, Q, Q), rne.mass_matrix(model, q),
           rne.bias_torques(model, q, qd), rne.gravity_torques(model, q), rne.forward_dynamics(model, q, qd, qdd),
           rne.forward_dynamics(model, Q, Q, Q), rne.fkine(model, q), rne.jacobian(model, q),
           rne.regressor(model, q, qd, qdd), *rne.rnea_derivatives(model, q, qd, qdd),
           rne.rnea(model, q, qd, qdd, f_tool=np.ones(6))]
    for method in ("rk4", "midpoint"):
        with warnings.catch_warnings():             # the tree's Coulomb friction on a fixed-step method: known
            warnings.simplefilter("ignore", rne.simulation.CoulombWarning)
            out.append(rne.simulate(model, q, qd, 0.02, torque=np.resize([0.1, -0.2], model.n), dt=0.005,
                                    method=method).q)
    return out


@pytest.fixture
def sentinel(tmp_path):
    path = tmp_path / "payload-ran"
    yield path
    assert not path.exists(), "a model's name ran as code"


def test_names_never_run_and_share_one_kernel(backend, sentinel):
    base = every_kind_tree()                            # every kind compiled: shared with test_compiled's
    assert base.viscous.any()
    reference = _exercise(base.replace(name="plain"))
    alive = []                          # the models stay alive: their shared modules are loaded once, not per name
    for name in _payloads(sentinel):
        model = base.replace(name=name)
        alive.append(model)
        if backend == "numba":
            rne.compile(model)
        for got, want in zip(_exercise(model), reference):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)       # the path may differ: rounding
    if backend == "numba":
        store = rne.codegen.cache.of(base.replace(name=_payloads(sentinel)[0]))
        comp = store.compiled("rnea", force=True)
        assert comp.module is rne.codegen.cache.of(base.replace(name="another")).compiled("rnea", force=True).module
        _assert_no_name_in_generated_text(_payloads(sentinel))


def test_urdf_robot_names_never_run(backend, sentinel):
    pytest.importorskip("pinocchio")
    models = []
    for k, name in enumerate(_payloads(sentinel)):
        path = sentinel.parent / f"r{k}.urdf"
        path.write_text(_urdf(name))
        model = rne.Model.from_urdf(path)
        assert model.name == name                       # kept as data, exactly
        models.append(model)
    reference = _exercise(models[0])
    for model in models[1:]:
        if backend == "numba":
            rne.compile(model, ["rnea", "fd", "mass"])
        for got, want in zip(_exercise(model), reference):
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)
    if backend == "numba":
        _assert_no_name_in_generated_text(_payloads(sentinel))


def _assert_no_name_in_generated_text(names):
    """Neither the modules in this process nor the files of the disk cache hold a name (or any line of one)."""
    texts = []
    for p in (compiled.cache_dir() or _nowhere()).glob("*.py"):
        try:
            texts.append(p.read_text())
        except FileNotFoundError:            # another test process's entry, rebuilt meanwhile: not this test's
            pass
    for module in list(sys.modules.values()):
        if getattr(module, "__name__", "").startswith("rne_kernel_") and module.__doc__:
            texts.append(module.__doc__)
    assert texts
    for text in texts:
        for name in names:
            assert "payload-ran" not in text and name not in text


class _nowhere:
    @staticmethod
    def glob(pattern):
        return []


def test_module_keys_are_letters_and_digits():
    with pytest.raises(ValueError, match="key"):
        compiled.load_module('x"; import os #', lambda cache: "")


@pytest.mark.parametrize("x", [0.0, -0.0, 1.5, -2.25e-300, 1e308, np.inf, -np.inf, np.nan, 5e-324])
def test_literals_evaluate_to_the_number(x):
    got = eval(literal(x), {"__builtins__": {}})       # no names: the literal alone
    assert (np.isnan(got) and np.isnan(x)) or (got == x and np.signbit(got) == np.signbit(x))
