"""The disk cache of compiled code: one private location, entries verified before they load, faults leave no trace.

Each test that loads from disk runs in a process of its own (a module once
imported is not read from disk again in the same process) with a cache
directory of its own.
"""

from __future__ import annotations

import json
import os
import pickle
import random
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytest.importorskip("numba")

from rne.codegen import cache, compiled, diskcache  # noqa: E402

# each test runs its own processes with the compiled tier on: a run that keeps the tier off (RNE_BACKEND=numpy,
# the pure tier) leaves them to the fast tier
pytestmark = pytest.mark.skipif(not cache.TIER, reason="the compiled tier is off (RNE_BACKEND=numpy)")

ROOT = Path(__file__).resolve().parents[2]

#: Compile (or load) two kernels and a short simulation of a small arm; print the numbers.
_WORK = """
import json, numpy as np, rne
m = rne.models.planar3()
q, qd = np.array([0.1, 0.2, 0.3]), np.array([0.3, -0.2, 0.1])
info = rne.compile(m, ["rnea", "fd"])
tr = rne.simulate(m, q, qd, 0.02, torque=np.ones(3), dt=0.005, method="rk4")
print(json.dumps({"rnea": rne.rnea(m, q, qd, q).tolist(), "fd": rne.forward_dynamics(m, q, qd, q).tolist(),
                  "q": tr.q[-1].tolist(), "cached": [v["cached"] for v in info.values()]}))
"""


def _run(code, cache_dir, **env):
    full = {k: v for k, v in os.environ.items() if not k.startswith(("RNE_", "NUMBA_"))}
    full.update(PYTHONPATH=str(ROOT), RNE_CACHE_DIR=str(cache_dir), RNE_BACKEND="numba", **env)
    res = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full, capture_output=True, text=True,
                         timeout=600)
    return res


def _numbers(res):
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


class _Payload:
    """A pickle that, loaded, writes a file: what a planted numba index would do."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return exec, (f"open({self.path!r}, 'w').write('ran')",)


def test_numba_cache_dir_is_never_used_for_rne_code(tmp_path):
    """``NUMBA_CACHE_DIR`` (shared, world-writable) is not where rne's machine code goes or comes from."""
    shared, cache, sentinel = tmp_path / "shared", tmp_path / "rne", tmp_path / "payload-ran"
    shared.mkdir(mode=0o777)
    os.chmod(shared, 0o1777)
    first = _numbers(_run(_WORK, cache, NUMBA_CACHE_DIR=str(shared)))
    assert not any(shared.rglob("*")), "rne's kernels were cached under NUMBA_CACHE_DIR"
    index = sorted((cache / "kernels" / "__pycache__").glob("*.nbi"))
    assert index, "nothing cached in RNE_CACHE_DIR"
    # plant an index in the folder numba would use for each module, under the names numba would read
    from numba.core.caching import _CacheLocator

    for py in (cache / "kernels").glob("k*.py"):
        folder = shared / _CacheLocator.get_suitable_cache_subpath(str(py))
        folder.mkdir(exist_ok=True)
        for nbi in index:
            if nbi.name.startswith(py.stem + "."):
                (folder / nbi.name).write_bytes(pickle.dumps(_Payload(sentinel)))
    for nbi in index:                                  # and nothing genuine for numba to find beside the module
        nbi.unlink()
    again = _numbers(_run(_WORK, cache, NUMBA_CACHE_DIR=str(shared)))
    assert not sentinel.exists(), "a planted index under NUMBA_CACHE_DIR was loaded"
    assert again["rnea"] == first["rnea"] and again["q"] == first["q"]


@pytest.mark.slow
def test_planted_index_of_a_second_user(tmp_path):
    """Another user's planted index in a shared ``NUMBA_CACHE_DIR`` never runs (as root: a real second uid)."""
    if not hasattr(os, "getuid") or os.getuid() != 0:
        pytest.skip("creating files as a second user needs root")
    import pwd

    try:
        nobody = pwd.getpwnam("nobody")
    except KeyError:
        pytest.skip("no 'nobody' user on this system")
    shared, cache, sentinel = tmp_path / "shared", tmp_path / "rne", tmp_path / "payload-ran"
    shared.mkdir()
    os.chmod(shared, 0o1777)
    os.chmod(tmp_path, 0o755)
    first = _numbers(_run(_WORK, cache))
    for nbi in (cache / "kernels" / "__pycache__").glob("*.nbi"):
        py = cache / "kernels" / (nbi.name.split(".")[0] + ".py")
        from numba.core.caching import _CacheLocator

        folder = shared / _CacheLocator.get_suitable_cache_subpath(str(py))
        folder.mkdir(exist_ok=True)
        os.chown(folder, nobody.pw_uid, nobody.pw_gid)
        planted = folder / nbi.name
        planted.write_bytes(pickle.dumps(_Payload(sentinel)))
        os.chown(planted, nobody.pw_uid, nobody.pw_gid)
        nbi.unlink()
    again = _numbers(_run(_WORK, cache, NUMBA_CACHE_DIR=str(shared)))
    assert not sentinel.exists()
    assert again["fd"] == first["fd"]


def test_a_read_only_cache_is_reported_unused(tmp_path, monkeypatch):
    cache = tmp_path / "rne"
    (cache / "kernels" / "__pycache__").mkdir(parents=True, mode=0o700)
    monkeypatch.setenv("RNE_CACHE_DIR", str(cache))
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p).startswith(str(cache)) else real(p, mode))
    monkeypatch.setattr(diskcache, "_WARNED", set())
    with pytest.warns(diskcache.CacheWarning, match="not writable"):
        assert diskcache.cache_dir() is None


#: Two kernels only: a flip that damages an entry costs its rebuild.
_SMALL = """
import json, numpy as np, rne
m = rne.models.planar3()
q, qd = np.array([0.1, 0.2, 0.3]), np.array([0.3, -0.2, 0.1])
info = rne.compile(m, ["rnea", "fd"])
print(json.dumps({"rnea": rne.rnea(m, q, qd, q).tolist(), "fd": rne.forward_dynamics(m, q, qd, q).tolist()}))
"""


@pytest.mark.slow
def test_every_file_of_an_entry_is_verified(tmp_path):
    """Bit flips in every kind of file of the cache: never an abort, never a wrong number; the entry is rebuilt."""
    cache = tmp_path / "rne"
    first = _numbers(_run(_SMALL, cache))
    files = sorted(p for p in (cache / "kernels").rglob("k*") if p.suffix in (".py", ".nbi", ".nbc", ".sha256"))
    kinds = {p.suffix for p in files}
    assert kinds == {".py", ".nbi", ".nbc", ".sha256"}, kinds
    rng = random.Random(20261221)
    pristine = {p: p.read_bytes() for p in files}
    flips = [(p, rng.randrange(len(pristine[p]) * 8)) for p in files for _ in range(2)]
    flips += [(p, rng.randrange(len(pristine[p]) * 8)) for p in rng.choices(files, k=max(0, 50 - len(flips)))]
    # each flip is tried alone, in a process that loads the damaged entry
    script = _FLIPS.replace("FILES", repr([(str(p), bit) for p, bit in flips]))
    res = _run(script, cache)
    assert res.returncode == 0, res.stderr[-3000:]
    for line in res.stdout.strip().splitlines():
        assert json.loads(line) == first


_FLIPS = """
import json, os, subprocess, sys
flips = FILES
work = sys.argv[0]
code = '''WORK'''
for path, bit in flips:
    data = bytearray(open(path, "rb").read())
    data[bit // 8] ^= 1 << (bit % 8)
    open(path, "wb").write(bytes(data))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    if res.returncode != 0:
        print(res.stderr[-2000:], file=sys.stderr)
        raise SystemExit(f"flip of bit {bit} in {path}: exit {res.returncode}")
    print(res.stdout.strip().splitlines()[-1])
""".replace("WORK", _SMALL)


def test_an_interrupted_compile_leaves_no_module(monkeypatch):
    monkeypatch.setenv("RNE_CACHE_DIR", "")
    key = "feedface" * 4

    def interrupted(cache):
        return "raise KeyboardInterrupt\n"

    for directory in (None, diskcache.cache_dir()):                 # in memory, and through the disk cache
        monkeypatch.setattr(diskcache, "cache_dir", lambda d=directory: d)
        with pytest.raises(KeyboardInterrupt):
            diskcache.load_module(key, interrupted)
        assert f"rne_kernel_{key}" not in sys.modules
    module, _ = diskcache.load_module(key, lambda cache: "x = 1\n")
    assert module.x == 1
    sys.modules.pop(f"rne_kernel_{key}")


def test_forked_children_run_batches(tmp_path):
    """After a parallel batch, children forked by multiprocessing run parallel batches, on threads of their own."""
    code = """
    import multiprocessing as mp, numpy as np, rne
    from rne.codegen import compiled
    m = rne.models.puma560()
    rne.compile(m, ["rnea"])
    Q = np.random.default_rng(0).uniform(-1, 1, (20000, m.n))                 # enough work for two threads
    want = rne.rnea(m, Q, Q, Q)                                   # over the cores
    assert compiled._POOL                                          # the parent's batch went over threads
    def child(k):
        err = float(np.abs(rne.rnea(m, Q, Q, Q) - want).max())
        threads = compiled._POOL[0]._threads                       # the child's batch, over live threads of its own
        assert threads and all(t.is_alive() for t in threads)     # (the parent's are not running in a child)
        return err
    with mp.get_context("fork").Pool(2) as pool:
        print(max(pool.map_async(child, range(4)).get(timeout=300)))
    """
    res = _run(code, tmp_path)
    assert res.returncode == 0, res.stderr[-3000:]
    assert float(res.stdout.strip().splitlines()[-1]) == 0.0


def test_the_cache_is_bounded(tmp_path, monkeypatch):
    directory = tmp_path / "kernels"
    (directory / "__pycache__").mkdir(parents=True)
    for k in range(12):
        key = f"{k:032x}"
        (directory / f"k{key}.py").write_text("")
        (directory / "__pycache__" / f"k{key}.f-1.py311.nbi").write_text("")
        (directory / f"k{key}.sha256").write_text("")
        os.utime(directory / f"k{key}.sha256", (1000 + k, 1000 + k))
    monkeypatch.setattr(diskcache, "MAX_ENTRIES", 5)
    diskcache._evict(directory, keep=f"{0:032x}")
    left = sorted(p.stem[1:] for p in directory.glob("k*.py"))
    assert left == sorted([f"{0:032x}", *(f"{k:032x}" for k in range(8, 12))])      # the newest, and the one in use
    assert len(list((directory / "__pycache__").iterdir())) == 5


def test_compiled_reexports_the_disk_cache():
    assert compiled.load_module is diskcache.load_module and compiled.CacheWarning is diskcache.CacheWarning
