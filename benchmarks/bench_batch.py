"""Batched dynamics throughput against Pinocchio (and Corke's toolbox when installed).

    python benchmarks/bench_batch.py            # full run, writes benchmarks/results/batch.md + PNGs
    python benchmarks/bench_batch.py --quick    # a few seconds: the smoke test of the test suite

rne evaluates a whole batch in one call; Pinocchio has no batch API, so its
numbers are a Python loop of single calls (what a user of its bindings writes).
All timings are best-of-several wall times, float64 unless stated.
"""

from __future__ import annotations

import argparse
import sys
import tracemalloc
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import RESULTS, best_time, machine, pinocchio_model, table, us, write  # noqa: E402

import rne  # noqa: E402
from rne.urdf import pinocchio_configuration  # noqa: E402

ARMS = {"ur5": None, "panda (fingers locked)": ("panda", ["panda_finger_joint1", "panda_finger_joint2"]),
        "talos_arm": None}
SCALING = ["double_pendulum_continuous", "ur5", "panda", "z1", "allegro_right_hand", "baxter", "talos", "talos_full"]


def states(model, N, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (N, model.n)), rng.uniform(-2, 2, (N, model.n)), rng.uniform(-3, 3, (N, model.n))


def pin_loops(pm, q, qd, qdd):
    import pinocchio as pin

    d = pm.createData()
    pq = [pinocchio_configuration(pm, x) for x in q]

    def loop(fn, *arrays):
        return lambda: [fn(pm, d, *args) for args in zip(*arrays)]

    return {
        "rnea": loop(pin.rnea, pq, qd, qdd),
        "mass_matrix": loop(pin.crba, pq),
        "forward_dynamics": loop(pin.aba, pq, qd, qdd),
        "gravity_torques": loop(pin.computeGeneralizedGravity, pq),
        "bias_torques": loop(pin.nonLinearEffects, pq, qd),
    }


def ours(model, q, qd, qdd):
    return {
        "rnea": lambda: rne.rnea(model, q, qd, qdd),
        "mass_matrix": lambda: rne.mass_matrix(model, q),
        "forward_dynamics": lambda: rne.forward_dynamics(model, q, qd, qdd),
        "gravity_torques": lambda: rne.gravity_torques(model, q),
        "bias_torques": lambda: rne.bias_torques(model, q, qd),
    }


def corke_loops(N):
    """Corke's Puma 560 (roboticstoolbox-python), if installed: rne over rows, inertia and accel per call."""
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    p560 = rtb.models.DH.Puma560()
    q, qd, qdd = states(rne.models.puma560(), N)
    return {"rnea": lambda: p560.rne(q, qd, qdd), "mass_matrix": lambda: [p560.inertia(x) for x in q[:100]],
            "forward_dynamics": lambda: [p560.accel(x, y, z) for x, y, z in zip(q[:100], qd[:100], qdd[:100])]}


def arm_table(N, repeat):
    rows, per = [], {}
    for label, spec in ARMS.items():
        name, lock = (spec if spec else (label, None))
        model, pm = pinocchio_model(name, lock)
        q, qd, qdd = states(model, N)
        mine, theirs = ours(model, q, qd, qdd), pin_loops(pm, q, qd, qdd)
        for algo in mine:
            t_ours = best_time(mine[algo], repeat=repeat) / N
            t_pin = best_time(theirs[algo], repeat=max(2, repeat // 2)) / N
            per[(label, algo)] = (t_ours, t_pin)
            rows.append([label, model.n, algo, us(t_ours), us(t_pin), f"{t_pin / t_ours:.2f}x"])
    return rows, per


def batch_sweep(sizes, repeat):
    model, pm = pinocchio_model("ur5")
    rows, curve = [], {"rne rnea": [], "rne forward_dynamics": [], "pinocchio rnea": [], "pinocchio aba": []}
    for N in sizes:
        q, qd, qdd = states(model, N)
        mine, theirs = ours(model, q, qd, qdd), pin_loops(pm, q, qd, qdd)
        number = max(1, 2000 // N)
        t = {k: best_time(f, repeat=repeat, number=number) / N for k, f in (
            ("rne rnea", mine["rnea"]), ("rne forward_dynamics", mine["forward_dynamics"]),
            ("pinocchio rnea", theirs["rnea"]), ("pinocchio aba", theirs["forward_dynamics"]))}
        for k, v in t.items():
            curve[k].append(v)
        rows.append([N] + [us(t[k]) for k in curve] + [f"{t['pinocchio rnea'] / t['rne rnea']:.2f}x"])
    return rows, curve


def dof_sweep(names, N, repeat):
    rows, pts = [], []
    for name in names:
        model, pm = pinocchio_model(name)
        q, qd, qdd = states(model, N)
        k = min(N, 200)
        mine, theirs = ours(model, q, qd, qdd), pin_loops(pm, q[:k], qd[:k], qdd[:k])
        t = {"rnea": best_time(mine["rnea"], repeat=repeat) / N,
             "mass_matrix": best_time(mine["mass_matrix"], repeat=repeat) / N,
             "pin rnea": best_time(theirs["rnea"], repeat=repeat) / k,
             "pin crba": best_time(theirs["mass_matrix"], repeat=repeat) / k}
        pts.append((model.n, t))
        rows.append([name, model.n] + [us(v) for v in t.values()] + [f"{t['rnea'] / model.n * 1e9:.0f}"])
    return rows, pts


def memory_run(N, chunk_repeat=1):
    model = rne.models.load("ur5")
    q, qd, qdd = states(model, N)
    t = best_time(lambda: rne.rnea(model, q, qd, qdd), repeat=chunk_repeat + 1)
    tracemalloc.start()  # a separate, traced call: tracing slows every allocation
    base = tracemalloc.get_traced_memory()[0]
    rne.rnea(model, q, qd, qdd)
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    inputs = 3 * q.nbytes
    return t / N, peak, inputs


def float32_table(N, repeat):
    rows = []
    for label, spec in ARMS.items():
        name, lock = (spec if spec else (label, None))
        model, _ = pinocchio_model(name, lock)
        q, qd, qdd = states(model, N)
        f32 = [a.astype(np.float32) for a in (q, qd, qdd)]
        for algo, f64, f32fn in (
            ("rnea", lambda: rne.rnea(model, q, qd, qdd), lambda: rne.rnea(model, *f32)),
            ("mass_matrix", lambda: rne.mass_matrix(model, q), lambda: rne.mass_matrix(model, f32[0])),
            ("forward_dynamics", lambda: rne.forward_dynamics(model, q, qd, qdd), lambda: rne.forward_dynamics(model, *f32)),
        ):
            a, b = f64(), f32fn()
            err = np.max(np.abs(b - a), axis=-1) / np.maximum(np.max(np.abs(a), axis=-1), 1e-300)
            t64, t32 = best_time(f64, repeat=repeat) / N, best_time(f32fn, repeat=repeat) / N
            rows.append([label, algo, us(t64), us(t32), f"{t64 / t32:.2f}x", f"{np.median(err):.1e}", f"{np.max(err):.1e}"])
    return rows


def plot(curve, sizes, pts, out_dir):
    """Log-log plots of the cost per state against batch size and against DOF."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []

    def figure(name, x, series, xlabel, title):
        fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
        for label, y in series.items():
            ax.loglog(x, np.array(y) * 1e6, "o-" if label.startswith("rne") else "s--", label=label)
        ax.set(xlabel=xlabel, ylabel="time per state [us]", title=title)
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        path = Path(out_dir) / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path

    by_dof = {("rne " + k if not k.startswith("pin") else k): [p[1][k] for p in pts]
              for k in ("rnea", "mass_matrix", "pin rnea", "pin crba")}
    return [figure("batch_size.png", sizes, curve, "batch size N [states]", "UR5: cost per state vs batch size"),
            figure("dof.png", [p[0] for p in pts], by_dof, "degrees of freedom n", "cost per state vs DOF")]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke test, numbers meaningless")
    parser.add_argument("--out", default=str(RESULTS), help="results folder (default benchmarks/results)")
    args = parser.parse_args(argv)
    quick = args.quick
    N = 200 if quick else 10_000
    repeat = 2 if quick else 5
    sizes = [1, 10, 100] if quick else [1, 10, 100, 1000, 10_000, 100_000]
    out = ["# Batched dynamics: rne vs Pinocchio", "", *(f"- {line}" for line in machine()),
           f"- N = {N} random states per call, float64; Pinocchio: a Python loop over the states", ""]
    rows, per = arm_table(N, repeat)
    out += ["## Time per state [us]", "", table(["robot", "n", "algorithm", "rne", "pinocchio loop", "speed-up"], rows), ""]
    corke = corke_loops(N)
    out += ["Corke's toolbox: " + ("installed; see the Puma rows" if corke else
                                   "roboticstoolbox-python is not installed here, so it is not compared."), ""]
    rows, curve = batch_sweep(sizes, repeat)
    out += ["## UR5: time per state [us] against batch size", "",
            table(["N", *curve, "rnea speed-up"], rows), ""]
    rows, pts = dof_sweep(SCALING[:3] if quick else SCALING, N // 4 if not quick else 50, repeat)
    out += ["## Time per state [us] against degrees of freedom", "",
            table(["robot", "n", "rne rnea", "rne mass_matrix", "pinocchio rnea", "pinocchio crba", "rne rnea ns/DOF"], rows), ""]
    big = 20_000 if quick else 1_000_000
    t_big, peak, inputs = memory_run(big)
    out += [f"## {big:,} UR5 states in one rnea call", "",
            f"{t_big * 1e6:.3g} us per state; peak memory {peak / 2**20:.0f} MiB "
            f"above the inputs ({inputs / 2**20:.0f} MiB): the result ({inputs / 3 / 2**20:.0f} MiB), the inputs "
            "laid out joint by joint, and the temporaries of one chunk; "
            f"against {per[('ur5', 'rnea')][0] * 1e6:.3g} us per state at N = {N}.", ""]
    out += ["## float32 against float64", "",
            table(["robot", "algorithm", "float64 [us]", "float32 [us]", "speed-up", "median rel. error", "max rel. error"],
                  float32_table(N, repeat)), ""]
    text = "\n".join(out)
    path = write("batch.md", text, args.out)
    plots = plot(curve, sizes, pts, args.out)
    print(text)
    print(f"\nwritten: {path}" + "".join(f", {p}" for p in plots))
    return 0


if __name__ == "__main__":
    sys.exit(main())
