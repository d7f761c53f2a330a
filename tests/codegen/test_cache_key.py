"""The kernel cache key follows the code: a changed source file of the package is a new key, never a stale result.

A copy of the package whose midpoint tableau differs (the second stage taken
at 0.6 h instead of 0.5 h) runs a simulation in a new process with the same
disk cache as the unchanged package: the key of the step differs, and the
compiled result equals the copy's own pure path, not the cached one.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from rne.codegen import compiled

ROOT = Path(__file__).resolve().parents[2]

_RUN = r"""
import json, sys
import numpy as np
import rne
from rne.codegen import cache, compiled, policy
from rne.simulation import compiled as sim

arm = rne.models.planar3()
q0, qd0, tau = np.array([0.1, 0.2, 0.3]), np.zeros(3), np.array([1.0, -2.0, 0.5])
policy.BACKEND, cache.TIER = "numpy", False
pure = rne.simulate(arm, q0, qd0, 0.05, torque=tau, dt=0.01, method="midpoint").q[-1]
policy.BACKEND, cache.TIER = "numba", True
fast = rne.simulate(arm, q0, qd0, 0.05, torque=tau, dt=0.01, method="midpoint").q[-1]
store = cache.of(arm)
print(json.dumps({"pure": pure.tolist(), "fast": fast.tolist(), "version": compiled.code_version(),
                  "step": sim._step_key(store, "midpoint", "constant"),
                  "compiled": store.memo(("simulate", "midpoint", "constant"), dict).get("step") is not None}))
"""


def _package(tmp_path, name, edit=None):
    root = tmp_path / name
    shutil.copytree(ROOT / "rne", root / "rne", ignore=shutil.ignore_patterns("__pycache__"))
    if edit:
        path = root / "rne" / "simulation" / "methods.py"
        text = path.read_text()
        old, new = edit
        assert old in text
        path.write_text(text.replace(old, new))
    return root


def _run(root, cache_dir):
    env = {k: v for k, v in os.environ.items() if not k.startswith("RNE_")}
    env.update(PYTHONPATH=str(root), RNE_CACHE_DIR=str(cache_dir), RNE_BACKEND="numba")
    res = subprocess.run([sys.executable, "-c", _RUN], env=env, capture_output=True, text=True, timeout=600,
                         cwd=str(root))
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_the_key_hashes_every_source_file(tmp_path):
    pytest.importorskip("numba")
    base = _package(tmp_path, "a")
    before = compiled._source_version(base / "rne")
    (base / "rne" / "transform.py").write_text((base / "rne" / "transform.py").read_text() + "\n# changed\n")
    assert compiled._source_version(base / "rne") != before
    assert compiled._source_version(ROOT / "rne") == compiled._source_version(_package(tmp_path, "b") / "rne")


@pytest.mark.slow
def test_a_changed_tableau_is_a_new_key_and_the_results_follow_the_code(tmp_path):
    pytest.importorskip("numba")
    cache_dir = tmp_path / "cache"
    tableau = ('"midpoint": Tableau(A=((0, 0), (0.5, 0)), b=(0, 1), c=(0, 0.5)',
               '"midpoint": Tableau(A=((0, 0), (0.6, 0)), b=(0, 1), c=(0, 0.6)')
    old = _run(_package(tmp_path, "old"), cache_dir)
    new = _run(_package(tmp_path, "new", tableau), cache_dir)
    assert old["version"] != new["version"] and old["step"] != new["step"]
    assert max(abs(a - b) for a, b in zip(old["pure"], new["pure"])) > 1e-6      # the edit changes the motion
    for run in (old, new):
        assert run["compiled"]                                                    # the compiled loop ran
        assert max(abs(a - b) for a, b in zip(run["fast"], run["pure"])) < 1e-12
