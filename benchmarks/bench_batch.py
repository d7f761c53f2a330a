"""Batched dynamics throughput: rne pure and compiled against Pinocchio (and Corke's toolbox when installed).

    python benchmarks/bench_batch.py            # full run, writes benchmarks/results/batch.md + PNGs
    python benchmarks/bench_batch.py --quick    # a few seconds: the smoke test of the test suite

rne evaluates a whole batch in one call, on two paths: pure (the generated
kernels on NumPy rows) and compiled (the same kernels compiled by numba, one
thread or all cores).  Pinocchio's batch calls are ``rneaInParallel`` and
``abaInParallel`` (C++ threads over a `pin.ModelPool`); for the other
algorithms its figure is a Python loop of single calls (what a user of its
bindings writes).  All timings are minima over interleaved rounds, float64
unless stated.  Compile times are measured cold, in a cache directory of the
run's own (removed afterwards), and warm: a new process loading the kernels.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import (RESULTS, Pure, best, compiled_model, machine, pin_parallel, pinocchio_model, pure_model,  # noqa: E402
                    run_with_own_cache, table, threads, tier, us, write)

import rne  # noqa: E402
from rne.codegen import cache as kernel_cache  # noqa: E402
from rne.urdf import pinocchio_configuration  # noqa: E402

ARMS = {"ur5": None, "panda (fingers locked)": ("panda", ["panda_finger_joint1", "panda_finger_joint2"]),
        "talos_arm": None}
SCALING = ["ur5", "panda", "baxter", "talos", "talos_full"]
ALGOS = {"rnea": "rnea", "mass_matrix": "mass", "forward_dynamics": "fd", "gravity_torques": "gravity",
         "bias_torques": "bias"}
CORES = os.cpu_count() or 1


def states(model, N, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (N, model.n)), rng.uniform(-2, 2, (N, model.n)), rng.uniform(-3, 3, (N, model.n))


def calls(model, q, qd, qdd):
    return {
        "rnea": lambda: rne.rnea(model, q, qd, qdd),
        "mass_matrix": lambda: rne.mass_matrix(model, q),
        "forward_dynamics": lambda: rne.forward_dynamics(model, q, qd, qdd),
        "gravity_torques": lambda: rne.gravity_torques(model, q),
        "bias_torques": lambda: rne.bias_torques(model, q, qd),
    }


def pin_calls(pm, q, qd, qdd, k=None):
    """Pinocchio: Python loops of single calls over the first ``k`` states, and the parallel calls."""
    import pinocchio as pin

    d = pm.createData()
    k = len(q) if k is None else k
    pq = np.array([pinocchio_configuration(pm, x) for x in q])
    loop = lambda fn, *arrays: lambda: [fn(pm, d, *args) for args in zip(*(a[:k] for a in arrays))]  # noqa: E731
    out = {
        "rnea": loop(pin.rnea, pq, qd, qdd),
        "mass_matrix": loop(pin.crba, pq),
        "forward_dynamics": loop(pin.aba, pq, qd, qdd),
        "gravity_torques": loop(pin.computeGeneralizedGravity, pq),
        "bias_torques": loop(pin.nonLinearEffects, pq, qd),
    }
    par = {}
    for t in sorted({1, CORES}):
        calls_t = pin_parallel(pm, t)
        par[t] = {"rnea": calls_t["rnea"](pq, qd, qdd), "forward_dynamics": calls_t["aba"](pq, qd, qdd)}
    return out, par, k


def measure(label, model, pm, N, repeat, algos):
    """Per state [s] of each algorithm: pure, compiled on 1 thread and on all cores, Pinocchio loop and parallel."""
    q, qd, qdd = states(model, N)
    pure = calls(pure_model(model), q, qd, qdd)
    comp_model, _ = compiled_model(model, [ALGOS[a] for a in algos], vectorized=True)
    comp = calls(comp_model, q, qd, qdd)
    loops, par, k = pin_calls(pm, q, qd, qdd)
    rows = {}
    for algo in algos:
        # the one-thread calls interleaved with each other; the multi-threaded ones apart (they load both cores)
        single = [t for t in par if algo in par[t] and t == 1]
        multi = [t for t in par if algo in par[t] and t > 1]
        t = best([Pure(pure[algo]), loops[algo]] + [par[c][algo] for c in single], number=1, repeat=repeat)
        if multi:
            t += best([par[c][algo] for c in multi], number=1, repeat=repeat)
        row = {"pure": t[0] / N, "pin loop": t[1] / k}
        for i, threads_ in enumerate(single + multi):
            row[f"pin parallel {threads_}"] = t[2 + i] / N
        if tier():
            for c in sorted({1, CORES}):
                with threads(c):
                    row[f"compiled {c}"] = best([comp[algo]], number=1, repeat=repeat)[0] / N
        rows[algo] = row
    return rows


def arm_table(N, repeat, quick):
    per = {}
    arms = list(ARMS.items())[:1] if quick else ARMS.items()
    for label, spec in arms:
        name, lock = (spec if spec else (label, None))
        model, pm = pinocchio_model(name, lock)
        per[label] = (model.n, measure(label, model, pm, N, repeat, list(ALGOS)))
    cols = ["pure", *(f"compiled {c}" for c in sorted({1, CORES}) if tier()), "pin loop",
            *(f"pin parallel {c}" for c in sorted({1, CORES}))]
    rows = []
    for label, (n, res) in per.items():
        for algo, r in res.items():
            best_pin = min(v for key, v in r.items() if key.startswith("pin"))
            mine = r.get("compiled 1", r["pure"])
            rows.append([label, n, algo] + [us(r[c]) if c in r else "-" for c in cols]
                        + [f"{best_pin / mine:.1f}x"])
    return per, cols, rows


def targets(per):
    """The goals at N = 1e4 on the UR5, with what was measured."""
    res = per["ur5"][1]
    rnea, mass, fd = res["rnea"], res["mass_matrix"], res["forward_dynamics"]
    out = []

    def goal(what, mine, ref, target):
        ratio = ref / mine
        out.append([what, us(mine), us(ref), f"{ratio:.1f}x", f">= {target}x", "yes" if ratio >= target else "no"])

    goal("pure `rnea` vs a loop of `pin.rnea`", rnea["pure"], rnea["pin loop"], 2.5)
    if "compiled 1" in rnea:
        goal("compiled `rnea` (1 thread) vs `rneaInParallel(1)`", rnea["compiled 1"], rnea["pin parallel 1"], 5)
        goal("compiled `rnea` (1 thread) vs a loop of `pin.rnea`", rnea["compiled 1"], rnea["pin loop"], 10)
        goal("compiled `mass_matrix` (1 thread) vs a loop of `pin.crba`", mass["compiled 1"], mass["pin loop"], 8)
        goal("compiled `forward_dynamics` (1 thread) vs `abaInParallel(1)`", fd["compiled 1"],
             fd["pin parallel 1"], 5)
        if CORES > 1:        # no target: below 8e6 operations the policy keeps a vectorized batch on one core
            for algo, r in (("rnea", rnea), ("mass_matrix", mass), ("forward_dynamics", fd)):
                ratio = r["compiled 1"] / r[f"compiled {CORES}"]
                out.append([f"compiled `{algo}`, {CORES} threads allowed vs 1 thread", us(r[f"compiled {CORES}"]),
                            us(r["compiled 1"]), f"{ratio:.1f}x", "- (one core by policy)", "-"])
    return out


def size_sweep(sizes, repeat):
    """UR5 rnea and forward dynamics per state against N: pure, compiled (all cores), Pinocchio."""
    model, pm = pinocchio_model("ur5")
    comp_model, _ = compiled_model(model, ["rnea", "fd"], vectorized=True)
    pmodel = pure_model(model)
    curve = {k: [] for k in ("pure rnea", "compiled rnea", "pin loop rnea", "rneaInParallel(1)",
                             "pure fd", "compiled fd", "pin loop aba", "abaInParallel(1)")}
    for N in sizes:
        q, qd, qdd = states(model, N)
        loops, par, _ = pin_calls(pm, q, qd, qdd)
        fns = {"pure rnea": Pure(lambda: rne.rnea(pmodel, q, qd, qdd)),
               "compiled rnea": lambda: rne.rnea(comp_model, q, qd, qdd),
               "pin loop rnea": loops["rnea"], "rneaInParallel(1)": par[1]["rnea"],
               "pure fd": Pure(lambda: rne.forward_dynamics(pmodel, q, qd, qdd)),
               "compiled fd": lambda: rne.forward_dynamics(comp_model, q, qd, qdd),
               "pin loop aba": loops["forward_dynamics"], "abaInParallel(1)": par[1]["forward_dynamics"]}
        if not tier():
            fns = {k: v for k, v in fns.items() if not k.startswith("compiled")}
        t = best(list(fns.values()), number=max(1, 2000 // N), repeat=repeat)
        for key, v in zip(fns, t):
            curve[key].append(v / N)
    curve = {k: v for k, v in curve.items() if v}
    rows = [[N] + [us(curve[k][i]) for k in curve] for i, N in enumerate(sizes)]
    return rows, curve


_LOAD = """
import json, sys, time, warnings
t0 = time.perf_counter()
import rne
sys.path.insert(0, {bench!r})
from common import pinocchio_model
warnings.simplefilter("ignore")
model, _ = pinocchio_model({name!r})
report = rne.compile(model, {kinds!r})
print(json.dumps({{"seconds": time.perf_counter() - t0, "kinds": {{k: r["seconds"] for k, r in report.items()}},
                   "cached": all(r["cached"] for r in report.values())}}))
"""


def new_process(name, kinds, cache):
    """A new process that imports rne, builds the robot and compiles (or loads) ``kinds`` with ``cache``."""
    code = _LOAD.format(bench=str(Path(__file__).resolve().parent), name=name, kinds=kinds)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1]), "RNE_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def scaling(names, N, repeat):
    """Batch rnea and mass matrix from 6 to 44 joints; compile (cold) and load (warm) times, new processes."""
    rows, pts = [], []
    for name in names:
        model, pm = pinocchio_model(name)
        q, qd, qdd = states(model, N)
        comp_model, _ = compiled_model(model, ["rnea", "mass"], vectorized=True)
        pmodel = pure_model(model)
        loops, par, k = pin_calls(pm, q, qd, qdd, k=min(N, 2000))
        fns = [Pure(lambda: rne.rnea(pmodel, q, qd, qdd)), Pure(lambda: rne.mass_matrix(pmodel, q)),
               par[1]["rnea"], loops["rnea"], loops["mass_matrix"]]
        t = best(fns, number=1, repeat=repeat)
        r = {"pure rnea": t[0] / N, "pure mass": t[1] / N, "rneaInParallel(1)": t[2] / N,
             "pin loop rnea": t[3] / k, "pin loop crba": t[4] / k}
        if tier():
            with threads(1):
                c = best([lambda: rne.rnea(comp_model, q, qd, qdd), lambda: rne.mass_matrix(comp_model, q)],
                         number=1, repeat=repeat)
            r["compiled rnea"], r["compiled mass"] = c[0] / N, c[1] / N
            with tempfile.TemporaryDirectory(prefix=f"rne-cold-{name}-") as cache:
                r["cold"] = new_process(name, ["rnea", "mass"], cache)       # an empty cache: compiles
                r["warm"] = new_process(name, ["rnea", "mass"], cache)       # the cache it filled: loads
        pts.append((model.n, r))
        row = [name, model.n, us(r["pure rnea"]), us(r.get("compiled rnea", np.nan)), us(r["rneaInParallel(1)"]),
               f"{r['rneaInParallel(1)'] / r.get('compiled rnea', r['pure rnea']):.1f}x",
               us(r["pure mass"]), us(r.get("compiled mass", np.nan)), us(r["pin loop crba"]),
               f"{r['pin loop crba'] / r.get('compiled mass', r['pure mass']):.1f}x"]
        if tier():
            cold, warm = r["cold"], r["warm"]
            row += [f"{cold['kinds']['rnea']:.2f} + {cold['kinds']['mass']:.2f}", f"{cold['seconds']:.2f}",
                    f"{warm['seconds']:.2f}" + ("" if warm["cached"] else " (not cached!)")]
        rows.append(row)
    return rows, pts


def memory_run(N):
    """A million UR5 states in one call: time per state and peak memory above the inputs (compiled and pure)."""
    model, _ = pinocchio_model("ur5")
    q, qd, qdd = states(model, N)
    out = {}
    for label, m, wrap in (("compiled", compiled_model(model, ["rnea"])[0], lambda f: f),
                           ("pure", pure_model(model), Pure)):
        if label == "compiled" and not tier():
            continue
        fn = wrap(lambda m=m: rne.rnea(m, q, qd, qdd))
        t = best([fn], number=1, repeat=2)[0]
        tracemalloc.start()                 # a separate, traced call: tracing slows every allocation
        base = tracemalloc.get_traced_memory()[0]
        fn()
        peak = tracemalloc.get_traced_memory()[1] - base
        tracemalloc.stop()
        out[label] = (t / N, peak)
    return out, 3 * q.nbytes


def float32_table(N, repeat, quick):
    """float32 against float64 on each path: time per state and the float32 error against float64."""
    rows = []
    arms = list(ARMS.items())[:1] if quick else ARMS.items()
    for label, spec in arms:
        name, lock = (spec if spec else (label, None))
        model, _ = pinocchio_model(name, lock)
        q, qd, qdd = states(model, N)
        f32 = [a.astype(np.float32) for a in (q, qd, qdd)]
        paths = [("pure", pure_model(model), Pure)]
        if tier():
            m = model.replace()
            for dtype in (np.float64, np.float32):              # the steady state: the vectorized forms built
                rne.compile(m, ["rnea", "mass", "fd"], dtype=dtype)
                for kind in ("rnea", "mass", "fd"):
                    kernel_cache.of(m).compiled(kind, dtype).lanes_compile()
            paths.append(("compiled", m, lambda f: f))
        for path, m, wrap in paths:
            for algo in ("rnea", "mass_matrix", "forward_dynamics"):
                f64 = wrap(lambda m=m, algo=algo: calls(m, q, qd, qdd)[algo]())
                f32fn = wrap(lambda m=m, algo=algo: calls(m, *f32)[algo]())
                a, b = f64(), f32fn()
                assert b.dtype == np.float32
                err = (np.max(np.abs(b - a).reshape(N, -1), axis=-1)
                       / np.maximum(np.max(np.abs(a).reshape(N, -1), axis=-1), 1e-300))
                t64, t32 = best([f64, f32fn], number=1, repeat=repeat)
                rows.append([label, path, algo, us(t64 / N), us(t32 / N), f"{t64 / t32:.2f}x",
                             f"{np.median(err):.1e}", f"{np.max(err):.1e}"])
    return rows


def corke(N, repeat):
    """Corke's Puma 560 (roboticstoolbox-python), if installed: its rne over rows against rne's."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    p560 = rtb.models.DH.Puma560()
    model = rne.models.puma560()
    q, qd, qdd = states(model, N)
    comp_model, _ = compiled_model(model, ["rnea"])
    t = best([lambda: p560.rne(q, qd, qdd), Pure(lambda: rne.rnea(pure_model(model), q, qd, qdd)),
              lambda: rne.rnea(comp_model, q, qd, qdd)], number=1, repeat=repeat)
    return [["Puma 560 `rnea` / `rne`", us(t[1] / N), us(t[2] / N) if tier() else "-", us(t[0] / N)]]


def plot(curve, sizes, pts, out_dir):
    """Log-log plots of the cost per state against batch size and against the number of joints."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []

    def figure(name, x, series, xlabel, title):
        fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
        for label, y in series.items():
            style = "o-" if label.startswith("compiled") else "^:" if label.startswith("pure") else "s--"
            ax.loglog(x, np.array(y) * 1e6, style, label=label)
        ax.set(xlabel=xlabel, ylabel="time per state [us]", title=title)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
        path = Path(out_dir) / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    keys = [k for k in ("pure rnea", "compiled rnea", "rneaInParallel(1)", "pure mass", "compiled mass",
                        "pin loop crba") if k in pts[0][1]]
    by_dof = {k: [p[1][k] for p in pts] for k in keys}
    return [figure("batch_size.png", sizes, curve, "batch size N [states]", "UR5: cost per state against batch size"),
            figure("dof.png", [p[0] for p in pts], by_dof, "joints n", "cost per state against joints (1 thread)")]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", "--quick", dest="quick", action="store_true",
                        help="tiny sizes: a smoke test, numbers meaningless (checks the figures are finite)")
    parser.add_argument("--out", default=str(RESULTS), help="results folder (default benchmarks/results)")
    args = parser.parse_args(argv)
    quick = args.quick
    N = 200 if quick else 10_000
    repeat = 2 if quick else 15
    sizes = [1, 10, 100] if quick else [1, 10, 100, 1000, 10_000, 100_000]
    out = ["# Batched dynamics: rne (pure and compiled) against Pinocchio", "",
           f"Measured {time.strftime('%Y-%m-%d')}" + (" (a --quick run: reduced sizes)" if quick else "") + ".", "",
           *(f"- {line}" for line in machine()),
           f"- N = {N} random states per call, float64. rne pure: the generated kernels on NumPy rows "
           "(`RNE_BACKEND=numpy`); compiled k: the same kernels compiled, their batch form vectorized across "
           "states (the steady state: the policy compiles that form once a kind's batches have paid for it, "
           "about 4 s of them), with k threads allowed (the policy runs a vectorized batch over the cores from "
           "8e6 operations on, so the UR5's 1e4 states stay on one core). Pinocchio: "
           "`rneaInParallel` / `abaInParallel` with k threads, else a Python loop of single calls.", ""]
    per, cols, rows = arm_table(N, repeat, quick)
    goal_rows = targets(per)
    out += ["## Targets (UR5, N = 1e4, float64)", "",
            table(["goal", "rne [us/state]", "Pinocchio [us/state]", "speed-up", "target", "met"], goal_rows), "",
            "The threads rows compare rne with rne (the `Pinocchio` column holds the one-thread time). Their "
            "target of 1.6x was set for the form of one state per loop trip; the vectorized form does the same "
            "batch about 3x faster, and on this machine two threads measured no faster on it below 8e6 "
            "operations (`rne.codegen.policy.LANES_THREAD_FACTOR`), so the policy keeps such batches on one core; "
            "the size sweep below shows the larger batches on both cores.", "",
            "## Time per state [us]", "",
            table(["robot", "n", "algorithm", *cols, "best Pinocchio / rne (1 thread)"], rows), ""]
    rtb = corke(N, repeat)
    out += (["## Corke's toolbox [us per state]", "",
             table(["call", "rne pure", "rne compiled", "roboticstoolbox"], rtb), ""] if rtb
            else ["Corke's toolbox: roboticstoolbox-python is not installed here, so it is not compared.", ""])
    rows, curve = size_sweep(sizes, repeat)
    out += ["## UR5: time per state [us] against batch size (compiled: all cores)", "",
            table(["N", *curve], rows), ""]
    names = SCALING[:2] if quick else SCALING
    rows, pts = scaling(names, 50 if quick else N, repeat)
    out += ["## Scaling with the number of joints (N = %d, 1 thread)" % (50 if quick else N), "",
            "Compile: seconds of a cold compile of the `rnea` + `mass` kernels in a new process with an empty "
            "cache; cold / warm: the wall time of that new process (import rne, build the robot, compile both) "
            "and of the next one, which loads them from the disk cache the first filled.", "",
            table(["robot", "n", "pure rnea", "compiled rnea", "rneaInParallel(1)", "speed-up", "pure mass",
                   "compiled mass", "pin.crba loop", "speed-up"]
                  + (["compile rnea + mass [s]", "cold process [s]", "warm process [s]"] if tier() else []),
                  rows), ""]
    big = 20_000 if quick else 1_000_000
    mem, inputs = memory_run(big)
    out += [f"## {big:,} UR5 states in one rnea call", ""]
    out += [f"- {label}: {t * 1e6:.3g} us per state, peak memory {peak / 2**20:.0f} MiB above the inputs "
            f"({inputs / 2**20:.0f} MiB)" for label, (t, peak) in mem.items()]
    out += ["", "The pure path works in chunks (the result, the inputs laid out joint by joint, one chunk's "
            "temporaries); the compiled one writes the result and nothing else.", ""]
    out += ["## float32 against float64", "",
            table(["robot", "path", "algorithm", "float64 [us]", "float32 [us]", "speed-up", "median rel. error",
                   "max rel. error"], float32_table(N, repeat, quick)), "",
            "Errors: per state, the largest deviation of the float32 result from the float64 one, relative to "
            "the largest entry of the float64 result.", ""]
    text = "\n".join(out)
    path = write("batch.md", text, args.out)
    plots = plot(curve, sizes, pts, args.out)
    print(text)
    print(f"\nwritten: {path}" + "".join(f", {p}" for p in plots))
    return 0


if __name__ == "__main__":
    run_with_own_cache(main)
