"""Long work tells the user: simulate's progress, its max_steps / max_seconds caps, dask's progress.

No test asserts a wall time: the caps are set so that they must be hit
(``max_seconds`` far below any step's cost) or never (a huge one), and the
displays are read for what they say, not when.
"""

import warnings

import numpy as np
import pytest

import rne
import rne.simulation.progress as progress
from rne.codegen import cache, policy
from rne.simulation import LimitError

FIELDS = ("t", "q", "qd", "qdd", "tau", "work_tau", "work_friction")
ADAPTIVE = ["RK45", "DOP853", "Radau", "BDF", "LSODA"]


def arm():
    return rne.models.craig3()                       # no Coulomb friction: the adaptive methods run smoothly


Q0 = np.radians([30.0, 30.0, 10.0])


def same(a, b):
    for key in FIELDS:
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.fixture(params=["numpy", "numba"])
def tier(request, monkeypatch):
    """The pure loop, and the compiled loop (compiled at once)."""
    if request.param == "numba" and not cache.TIER:
        pytest.skip("the compiled tier is off")
    monkeypatch.setattr(policy, "BACKEND", request.param)
    return request.param


# ------------------------------------------------------------------ the display
def test_fixed_step_progress_shows_a_bar_and_changes_nothing(tier, capsys):
    plain = rne.simulate(arm(), Q0, np.zeros(3), 0.5, torque=np.ones(3), every=0.01)
    shown = rne.simulate(arm(), Q0, np.zeros(3), 0.5, torque=np.ones(3), every=0.01, progress=True)
    same(plain, shown)
    err = capsys.readouterr().err
    if progress._tqdm() is not None:
        assert "simulate rk4 (craig3)" in err and "100%" in err and "t = 0.5 of 0.5 s" in err
    else:
        assert "simulate rk4 (craig3): 100%" in err


def test_without_tqdm_a_plain_line_at_every_tenth(monkeypatch, capsys):
    monkeypatch.setattr(progress, "_tqdm", lambda: None)
    rne.simulate(arm(), Q0, np.zeros(3), 0.4, method="euler", progress=True)
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("simulate euler")]
    assert lines[0].startswith("simulate euler (craig3):   0% (t = 0 of 0.4 s")
    assert lines[-1].startswith("simulate euler (craig3): 100% (t = 0.4 of 0.4 s")
    percents = [int(line.split(":")[1].split("%")[0]) for line in lines]
    assert percents == sorted(set(percents)) and len(percents) <= 11


def test_a_run_in_spans_is_the_run_in_one_call(tier, monkeypatch):
    """Many spans (a tiny wall time per span): the same numbers as one call, one arm and an ensemble."""
    monkeypatch.setattr(progress, "_tqdm", lambda: None)
    real = progress.Pace.__init__

    def tiny(self, steps, h, display, max_seconds=None, target=0.2):
        real(self, steps, h, display, max_seconds, target=1e-9)
    monkeypatch.setattr(progress.Pace, "__init__", tiny)
    q0 = Q0 + np.random.default_rng(0).normal(0, 0.05, (4, 3))
    for start in (Q0, q0):
        plain = rne.simulate(arm(), start, np.zeros(3), 0.3, torque=np.ones(3), every=0.003)
        spans = rne.simulate(arm(), start, np.zeros(3), 0.3, torque=np.ones(3), every=0.003, progress=True)
        same(plain, spans)
        assert plain.nfev == spans.nfev


@pytest.mark.parametrize("method", ADAPTIVE + ["stick_slip"])
def test_adaptive_progress_changes_nothing(method, capsys):
    model = rne.models.craig3().replace(coulomb=np.full((3, 2), 0.5)) if method == "stick_slip" else arm()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rne.CoulombWarning)
        plain = rne.simulate(model, Q0, np.zeros(3), 0.3, method=method, every=0.01)
        shown = rne.simulate(model, Q0, np.zeros(3), 0.3, method=method, every=0.01, progress=True)
    same(plain, shown)
    assert plain.nfev == shown.nfev
    assert f"simulate {method} (craig3)" in capsys.readouterr().err


# ------------------------------------------------------------------ caps
@pytest.mark.parametrize("method", ADAPTIVE + ["stick_slip"])
def test_max_steps_ends_an_adaptive_run_naming_the_time_reached(method):
    model = rne.models.craig3().replace(coulomb=np.full((3, 2), 0.5)) if method == "stick_slip" else arm()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rne.CoulombWarning)
        full = rne.simulate(model, Q0, np.zeros(3), 0.3, method=method)
        stopped = rf"{method} stopped at t = .* s of 0.3 s after max_steps = 4 steps"
        with pytest.raises(LimitError, match=stopped) as info:
            rne.simulate(model, Q0, np.zeros(3), 0.3, method=method, max_steps=4)
    err = info.value
    assert isinstance(err, RuntimeError) and err.limit == "max_steps" and 0 < err.t < 0.3
    part = err.trajectory
    assert part.t[-1] <= err.t and len(part.t) < len(full.t)
    # the samples so far are the full run's: the cap changed no step
    np.testing.assert_array_equal(part.q, full.q[:len(part.t)])
    assert rne.simulate(model, Q0, np.zeros(3), 0.3, method=method, max_steps=10**6).t[-1] == 0.3


def test_max_seconds_ends_an_adaptive_run():
    with pytest.raises(LimitError, match="max_seconds") as info:
        rne.simulate(arm(), Q0, np.zeros(3), 0.3, method="RK45", max_seconds=1e-9)
    assert info.value.limit == "max_seconds" and info.value.t < 0.3


def test_max_seconds_ends_a_fixed_step_run_with_its_records(tier):
    full = rne.simulate(arm(), Q0, np.zeros(3), 2.0, torque=np.ones(3), every=0.01)
    with pytest.raises(LimitError, match=r"rk4 stopped at t = .* s of 2 s after max_seconds") as info:
        rne.simulate(arm(), Q0, np.zeros(3), 2.0, torque=np.ones(3), every=0.01, max_seconds=1e-9)
    err = info.value
    assert err.limit == "max_seconds" and 0 < err.t < 2.0
    part = err.trajectory
    assert 0 < len(part.t) < len(full.t) and part.t[-1] <= err.t
    np.testing.assert_array_equal(part.q, full.q[:len(part.t)])


def test_max_steps_refuses_a_long_fixed_step_run_before_it_starts():
    with pytest.raises(LimitError, match=r"500 steps of 0.001 s, more than max_steps = 100; it would reach "
                                         r"t = 0.1 s") as info:
        rne.simulate(arm(), Q0, np.zeros(3), 0.5, max_steps=100)
    assert info.value.t == pytest.approx(0.1) and info.value.trajectory is None
    assert len(rne.simulate(arm(), Q0, np.zeros(3), 0.5, max_steps=500).t) == 501


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_max_steps_is_a_positive_whole_number(bad):
    with pytest.raises(ValueError, match="max_steps"):
        rne.simulate(arm(), Q0, np.zeros(3), 0.1, max_steps=bad)


def test_max_seconds_is_positive():
    with pytest.raises(ValueError, match="max_seconds"):
        rne.simulate(arm(), Q0, np.zeros(3), 0.1, max_seconds=-1.0)
    with pytest.raises(TypeError, match="max_seconds"):
        rne.simulate(arm(), Q0, np.zeros(3), 0.1, max_seconds="1")


# ------------------------------------------------------------------ dask
def test_distributed_simulate_shows_dask_progress(capsys):
    distributed = pytest.importorskip("distributed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                           dashboard_address=None)
        client = distributed.Client(cluster)
    try:
        q0 = Q0 + np.random.default_rng(1).normal(0, 0.05, (3, 3))
        quiet = rne.distributed.simulate(arm(), q0, np.zeros(3), 0.05, method="RK45", client=client)
        assert "Completed" not in capsys.readouterr().out
        shown = rne.distributed.simulate(arm(), q0, np.zeros(3), 0.05, method="RK45", client=client, progress=True)
        assert "100% Completed" in capsys.readouterr().out
        same(quiet, shown)
    finally:
        client.close()
        cluster.close()
