"""The compiled tier's uses of numba and NumPy internals have a way out: a slower public path, one warning.

In a process of its own: the C-level entry point off (``RNE_ENTRY=0``) and
numba's dispatcher internals made to fail; every compiled kind, batches, a
compiled simulation loop still give the reference path's numbers.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow                               # two processes that compile: the slow tier

_CODE = """
import json, warnings
import numpy as np
warnings.simplefilter("always")
from rne.codegen import compiled, entry
if BREAK:
    def renamed(dispatcher):
        raise AttributeError("overloads")                 # a numba release that renamed its internals
    compiled._internal_entry_point = renamed
import rne
from rne.codegen import cache

m = rne.models.planar3().with_payload(0.0123)
rng = np.random.default_rng(3)
q, qd, x = rng.normal(size=(3, 3))
Q = rng.normal(size=(7, 3))
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    rne.compile(m, ["rnea", "fd", "mass", "gravity", "bias"])
    got = {"rnea": rne.rnea(m, q, qd, x), "fd": rne.forward_dynamics(m, q, qd, x), "mass": rne.mass_matrix(m, q),
           "gravity": rne.gravity_torques(m, q), "bias": rne.bias_torques(m, q, qd),
           "batch": rne.rnea(m, Q, Q, Q, kernel=True),
           "sim": rne.simulate(m, q, qd, 0.05, torque=np.ones(3), dt=0.01, method="rk4").q[-1]}
want = {"rnea": rne.rnea(m, q, qd, x, kernel=False), "fd": rne.forward_dynamics(m, q, qd, x, kernel=False),
        "mass": rne.mass_matrix(m, q, kernel=False), "gravity": rne.gravity_torques(m, q, kernel=False),
        "bias": rne.bias_torques(m, q, qd, kernel=False), "batch": rne.rnea(m, Q, Q, Q, kernel=False)}
errors = {k: float(np.abs(got[k] - want[k]).max() / max(1.0, np.abs(want[k]).max())) for k in want}
plan = cache.of(m).memo(("simulate", "rk4", "constant"), dict)
runner = type(cache.of(m).one_state("rnea")).__name__
print(json.dumps({"errors": errors, "runner": runner, "loop": plan.get("step") is not None,
                  "warnings": [str(w.message) for w in caught if issubclass(w.category, entry.InternalsWarning)]}))
"""


def _run(tmp_path, **env):
    full = {k: v for k, v in os.environ.items() if not k.startswith("RNE_")}
    full.update(PYTHONPATH=str(ROOT), RNE_CACHE_DIR=str(tmp_path), RNE_BACKEND="numba", **env)
    code = textwrap.dedent(_CODE).replace("BREAK", str(env.pop("BREAK", "0") == "1"))
    res = subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("broken", [False, True], ids=["entry off", "entry off, dispatcher internals renamed"])
def test_the_compiled_tier_works_without_its_internals(tmp_path, broken):
    out = _run(tmp_path, RNE_ENTRY="0", **({"BREAK": "1"} if broken else {}))
    assert out["runner"] == "function"                      # not the entry point's builtin
    assert out["loop"]                                      # the compiled simulation loop ran
    for kind, err in out["errors"].items():
        assert err < 1e-13, (kind, err)
    if broken:
        assert len(out["warnings"]) == 1 and "numba's dispatcher internals" in out["warnings"][0]
    else:
        assert out["warnings"] == []                        # RNE_ENTRY=0 is a choice, not a fault
