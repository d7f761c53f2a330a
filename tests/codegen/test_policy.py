"""The choice of path (rne.codegen.policy): a kernel where it pays, a bounded number of compiled modules."""

import gc

import numpy as np
import pytest

import rne
from conftest import random_links
from rne.codegen import cache, policy


def test_choice_rule(rng):
    small = cache.of(rne.models.puma560())
    assert small.takes_kernel(None) and small.takes_kernel(True)
    assert not small.takes_kernel(False)
    assert small.takes_kernel(None, "fd", 10**6)                           # structured: kernel at every N
    big = rne.Model.from_mdh(random_links(rng, 40), check_inertia=False)     # 820 pairs
    assert not cache.of(big).takes_kernel(None) and cache.of(big).takes_kernel(True)
    # the rule itself is a function of numbers: no model, no kernel, the operations asked only for batches
    rule = lambda **kw: policy.use_kernel(None, "rnea", **{"pairs": 21, "n": 6, **kw})     # noqa: E731
    never = lambda: 1 / 0                                                                # noqa: E731
    assert rule(size=policy.LOOP, ops=never) and not rule(size=policy.LOOP + 1, ops=lambda: 161 * 6)
    assert rule(size=policy.LOOP + 1, ops=lambda: 160 * 6) and not rule(pairs=policy.MAX_PAIRS + 1)
    assert not rule(generated=False, uses=lambda: policy.WARMUP - 1) and rule(generated=False, uses=lambda: 3)
    assert not rule(generated=False, uses=lambda: 99, variants=policy.MAX_VARIANTS)
    q = np.zeros(40)
    rne.rnea(big, q, q, q)
    assert not any(held.kernel for _, held in cache.of(big).slots())      # no kernel was generated


def test_dropped_models_release_their_modules_and_the_policy_is_bounded(monkeypatch):
    """A dropped model's compiled modules leave sys.modules unless a live model of the same numbers uses them;
    beyond MAX_MODULES the default policy compiles nothing more (one warning), rne.compile still does."""
    pytest.importorskip("numba")
    import sys

    from rne.codegen import modules

    monkeypatch.setattr(policy, "BACKEND", "numba")          # the policy would compile at once
    monkeypatch.setattr(cache, "TIER", True)
    a = rne.models.planar3().replace(gravity=(0.0, -9.7531, 0.0))
    twin = a.replace(name="same numbers")
    name = cache.of(a).compiled("rnea", force=True).module.__name__
    assert cache.of(twin).compiled("rnea", force=True).module.__name__ == name
    del a
    gc.collect()
    assert name in sys.modules                              # the twin still uses it
    del twin
    gc.collect()
    assert name not in sys.modules
    monkeypatch.setattr(modules, "MAX_MODULES", modules._LOADED[0])
    monkeypatch.setattr(modules, "_LOADED", [modules._LOADED[0], False])
    b = rne.models.planar3().replace(gravity=(0.0, -9.7532, 0.0))
    with pytest.warns(modules.CacheWarning, match="RNE_MAX_MODULES"):
        assert cache.of(b).compiled("rnea") is None
    np.testing.assert_allclose(rne.rnea(b, np.ones(3), np.ones(3), np.ones(3)),
                               rne.rnea(b, np.ones(3), np.ones(3), np.ones(3), kernel=False), rtol=1e-13)
    assert rne.compile(b, ["rnea"])["rnea"]["cached"] in (True, False)      # explicit compiles are not bounded
    assert cache.of(b).compiled("rnea") is not None


class _Clock:
    """A clock that moves ``tick`` seconds at each reading: the policy's measurements made exact."""

    def __init__(self, tick):
        self.t, self.tick = 0.0, tick

    def __call__(self):
        self.t += self.tick
        return self.t


def test_the_policy_counts_the_pure_paths_measured_seconds(monkeypatch):
    """Batches: the seconds the pure path took by the policy's clock decide the compile, not an estimate."""
    monkeypatch.setattr(policy, "BACKEND", "auto")
    arm = rne.models.planar3().replace(gravity=(0.0, -9.7656, 0.0))       # a model of this test's own
    store = cache.of(arm)
    kern, Q = store.get("rnea"), np.full((50, 3), 0.1)
    clock = _Clock(0.0)
    monkeypatch.setattr(policy, "clock", clock)
    seen = []
    monkeypatch.setattr(policy, "pays", lambda spent, *args: seen.append(spent) or False)
    rne.rnea(arm, Q, Q, Q)                          # nothing measured yet: the prior prices the call at hand
    meter = store.meter("rnea")
    assert meter.seconds == 0.0 and meter.runs == 1
    clock.tick = 2.5
    rne.rnea(arm, Q, Q, Q)                          # measured: 2.5 s by the clock
    assert meter.seconds == 2.5 and meter.runs == 2
    rne.rnea(arm, Q, Q, Q)
    if cache.TIER:
        work = 50 * kern.ops
        prior = work * policy.PURE_PER_OP["rows"]
        # the calls' looks (after the one-state runner's, which declines batches): the prior prices the first
        # two (the first run measured 0 s), then 2.5 s measured and the batch at hand at 2.5 s per two batches
        assert seen[-3:] == [pytest.approx(prior), pytest.approx(prior), pytest.approx(2.5 + 1.25)]
    text = rne.runtime.explain(arm)
    row = next(line for line in text.splitlines() if line.startswith("rnea "))
    assert row.split()[2:4] == ["3", "5"], text     # calls, seconds measured


def test_the_one_state_path_and_the_simulation_loop_count_measured_seconds(monkeypatch):
    """One-state calls add their measured seconds every PROMOTE_EVERY calls; a pure simulation loop its own."""
    pytest.importorskip("numba")
    if not cache.TIER:
        pytest.skip("the compiled tier is off: nothing to count towards")
    from rne.simulation import run

    monkeypatch.setattr(policy, "BACKEND", "auto")
    monkeypatch.setattr(cache, "PROMOTE_EVERY", 10)
    clock = _Clock(0.5)
    monkeypatch.setattr(policy, "clock", clock)
    seen = []
    monkeypatch.setattr(policy, "pays", lambda spent, *args: seen.append(spent) or False)
    arm = rne.models.planar3().replace(gravity=(0.0, -9.7657, 0.0))
    q = np.array([0.1, 0.2, 0.3])
    for _ in range(25):
        rne.gravity_torques(arm, q)
    meter = cache.of(arm).meter("gravity")
    assert meter.runs == 20 and meter.seconds == pytest.approx(20 * 0.5)     # two looks, ten calls each
    assert seen[-2:] == [pytest.approx(5.0), pytest.approx(10.0)]
    assert cache.of(arm).compiled("gravity") is None
    looks = []
    monkeypatch.setattr(run, "pays", lambda spent, *args: looks.append(spent) or False)
    monkeypatch.setattr(run, "loop_ready", lambda: True)
    for _ in range(2):
        rne.simulate(arm, q, np.zeros(3), 0.01, torque=np.ones(3), dt=0.005, method="euler")
    plan = run.step_plan(cache.of(arm), "euler", "constant")
    assert plan["step"] is None and plan["meter"].runs == 2
    assert plan["meter"].seconds == pytest.approx(2 * 0.5)                   # each run: one tick, measured
    assert looks[1] == pytest.approx(0.5 + 0.5)     # the second run priced at the first's measured rate
