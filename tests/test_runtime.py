"""rne.runtime: compiling ahead by the public names, and what the runtime chose, inspectable."""

import numpy as np
import pytest

import rne
from rne.codegen import cache


def test_explain_reports_each_kind_and_why():
    arm = rne.models.planar3().replace(gravity=(0.0, -9.7654, 0.0))       # a model of this test's own
    assert "(no call yet)" in rne.runtime.explain(arm)
    q = np.array([0.1, 0.2, 0.3])
    for _ in range(3):
        rne.rnea(arm, q, q, q)
    rne.mass_matrix(arm, np.zeros((100, 3)))
    text = rne.runtime.explain(arm)
    lines = {line.split()[0]: line for line in text.splitlines()[2:]}
    assert {"rnea", "mass"} <= set(lines), text
    for kind in ("rnea", "mass"):
        assert lines[kind].split()[1] in ("compiled", "kernel"), lines[kind]
    if not cache.TIER:
        assert "the compiled tier is off" in lines["rnea"]
    with pytest.raises(TypeError, match="model must be an rne.Model"):
        rne.runtime.explain("ur5")


def test_compile_takes_the_public_names_and_simulate():
    if not cache.TIER:
        with pytest.raises(RuntimeError, match="compiled tier is off"):
            rne.compile(rne.models.planar3(), ["forward_dynamics"])
        return
    arm = rne.models.planar3().replace(gravity=(0.0, -9.7655, 0.0))
    info = rne.compile(arm, ["forward_dynamics", "mass_matrix", "fd", "simulate"])
    assert set(info) == {"forward_dynamics", "mass_matrix", "fd", "simulate"}
    assert all(set(v) == {"seconds", "cached"} for v in info.values())
    store = cache.of(arm)
    assert store.is_compiled("fd") and store.is_compiled("mass")
    tr = rne.simulate(arm, np.zeros(3), np.zeros(3), 0.02, torque=np.ones(3), dt=0.01)   # too short to pay alone
    assert store.memo(("simulate", "rk4", "constant"), dict)["step"] is not None
    assert "simulate rk4 constant" in rne.runtime.explain(arm) and np.isfinite(tr.q).all()
    with pytest.raises(ValueError, match="kinds: unknown"):
        rne.compile(arm, ["forward_dynamic"])
    with pytest.raises(ValueError, match="method"):
        rne.compile(arm, ["simulate"], method="RK45")
    with pytest.raises(ValueError, match="'ensemble' compiles a fixed-step explicit method"):
        rne.compile(arm, ["ensemble"], method="implicit_damping")


def test_compile_ensemble_builds_the_step_vectorized_across_arms():
    if not cache.TIER:
        pytest.skip("the compiled tier is off")
    from rne.simulation.run import step_plan

    arm = rne.models.planar3().replace(gravity=(0.0, -9.7654, 0.0))
    info = rne.compile(arm, "ensemble", method="midpoint")
    assert set(info) == {"ensemble"} and set(info["ensemble"]) == {"seconds", "cached"}
    plan = step_plan(cache.of(arm), "midpoint", "constant")
    assert plan["step"] is not None and plan["lanes"] is not None
    tr = rne.simulate(arm, np.zeros((16, 3)), np.zeros(3), 0.02, torque=np.ones(3), method="midpoint")
    assert np.isfinite(tr.q).all() and "the step vectorized across arms is compiled" in rne.runtime.explain(arm)
