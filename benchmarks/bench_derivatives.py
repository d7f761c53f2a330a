"""Exact derivatives of the dynamics: rne against Pinocchio's analytical ones, UR5.

Measures, in one run with the calls interleaved (minimum over repeats):

* one call: ``rne.rnea_derivatives`` / ``rne.forward_dynamics_derivatives``
  (default path: the generated kernel on Python floats), the bare kernel on
  lists, the reference path (``kernel=False``), against
  ``pin.computeRNEADerivatives`` / ``pin.computeABADerivatives`` called from
  Python; and where the time goes (operations of the kernel, cost per operation);
* a batch of N = 10^4 states in one call against a Python loop of Pinocchio's
  calls and a Python loop of rne's one-state calls;
* the agreement with Pinocchio on the same states.

Writes ``derivatives.md`` into ``benchmarks/results/`` (or ``--out``);
``--quick`` is a smoke run of a few seconds.

    PYTHONPATH=. python benchmarks/bench_derivatives.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

import rne  # noqa: E402
from common import machine, pinocchio_model, table, write  # noqa: E402
from rne.codegen import cache  # noqa: E402
from rne.urdf import pinocchio_configuration  # noqa: E402


def best(fns, repeat, budget=2e-3):
    """Minimum seconds per call of each function, the functions interleaved."""
    numbers = []
    for fn in fns:
        t0 = time.perf_counter()
        fn()
        numbers.append(max(1, int(budget / max(time.perf_counter() - t0, 1e-9))))
    times = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            t0 = time.perf_counter()
            for _ in range(numbers[i]):
                fn()
            times[i] = min(times[i], (time.perf_counter() - t0) / numbers[i])
    return times


def us(s):
    return f"{s * 1e6:.3g}"


def one_call(model, pm, repeat):
    import pinocchio as pin

    rng = np.random.default_rng(1)
    q, qd, x = rng.uniform(-2, 2, (3, model.n))
    pq = pinocchio_configuration(pm, q)
    d = pm.createData()
    store = cache.of(model)
    rows = []
    for ours, kind, theirs, label in [
        (rne.rnea_derivatives, "rnea_derivatives", pin.computeRNEADerivatives, "computeRNEADerivatives"),
        (rne.forward_dynamics_derivatives, "fd_derivatives", pin.computeABADerivatives, "computeABADerivatives"),
    ]:
        t0 = time.perf_counter()
        kern = store.get(kind)
        generated = time.perf_counter() - t0
        lists = (q.tolist(), qd.tolist(), x.tolist())
        single = kern.single
        t_pin, t_ours, t_single, t_ref = best([
            lambda: theirs(pm, d, pq, qd, x), lambda: ours(model, q, qd, x), lambda: single(*lists),
            lambda: ours(model, q, qd, x, kernel=False)], repeat)
        rows.append(dict(name=ours.__name__, pin=label, t_pin=t_pin, t_ours=t_ours, t_single=t_single, t_ref=t_ref,
                         ops=kern.ops, generated=generated))
    t_rnea_pin, t_rnea = best([lambda: pin.rnea(pm, d, pq, qd, x), lambda: rne.rnea(model, q, qd, x)], repeat)
    return rows, dict(pin=t_rnea_pin, ours=t_rnea, ops=store.get("rnea").ops)


def batch(model, pm, N, repeat):
    import pinocchio as pin

    rng = np.random.default_rng(2)
    q, qd, x = rng.uniform(-2, 2, (3, N, model.n))
    pq = [pinocchio_configuration(pm, s) for s in q]
    d = pm.createData()
    few = max(N // 20, 1)                    # the loop of one-state rne calls: timed on a part, per state

    def pin_loop():
        for a, b, c in zip(pq, qd, x):
            pin.computeRNEADerivatives(pm, d, a, b, c)

    def rne_loop():
        for a, b, c in zip(q[:few], qd[:few], x[:few]):
            rne.rnea_derivatives(model, a, b, c)

    t_batch, t_pin, t_loop = best([lambda: rne.rnea_derivatives(model, q, qd, x), pin_loop, rne_loop], repeat, 0)
    return dict(N=N, batch=t_batch / N, pin=t_pin / N, loop=t_loop / few)


def agreement(model, pm, states=20):
    import pinocchio as pin

    rng = np.random.default_rng(3)
    d = pm.createData()
    worst = np.zeros(5)
    for _ in range(states):
        q, qd, x = rng.uniform(-2, 2, (3, model.n))
        pq = pinocchio_configuration(pm, q)
        ref = [a.copy() for a in pin.computeRNEADerivatives(pm, d, pq, qd, x)[:2]]
        ref += [a.copy() for a in pin.computeABADerivatives(pm, d, pq, qd, x)]
        ours = rne.rnea_derivatives(model, q, qd, x) + rne.forward_dynamics_derivatives(model, q, qd, x)
        worst = np.maximum(worst, [np.abs(a - b).max() / np.abs(b).max() for a, b in zip(ours, ref)])
    return worst


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="seconds-long smoke test")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="output directory")
    args = ap.parse_args(argv)
    repeat, N = (3, 200) if args.quick else (40, 10_000)
    model, pm = pinocchio_model("ur5")
    calls, rnea = one_call(model, pm, repeat)
    b = batch(model, pm, N, 3 if args.quick else 7)
    worst = agreement(model, pm, 3 if args.quick else 20)

    md = ["# Exact derivatives of the dynamics: rne vs Pinocchio (UR5)", ""]
    md += [f"Generated by `benchmarks/bench_derivatives.py{' --quick' if args.quick else ''}`.", ""]
    md += [f"- {line}" for line in machine()] + [""]
    md += ["rne differentiates its one Newton-Euler recursion with forward-mode dual numbers; the generated "
           "kernel is that recursion traced once per model, with the structurally zero derivatives folded away. "
           "Pinocchio's derivatives are hand-derived analytical algorithms in C++. All times are minima over "
           "repeats, rne's and Pinocchio's calls interleaved, on a shared 2-core machine.", ""]
    md += ["## One call [us]", ""]
    md.append(table(["rne function", "rne (default)", "bare kernel on lists", "reference path", "Pinocchio", "Pinocchio call",
                     "rne / Pinocchio", "kernel operations", "generated once in [s]"],
                    [[c["name"], us(c["t_ours"]), us(c["t_single"]), us(c["t_ref"]), us(c["t_pin"]), c["pin"],
                      f"{c['t_ours'] / c['t_pin']:.1f}x", c["ops"], f"{c['generated']:.2f}"] for c in calls]))
    c = calls[0]
    per_op = c["t_single"] / c["ops"]
    md += ["", "### Where the time goes", "",
           f"- The `rnea_derivatives` kernel is {c['ops']} arithmetic operations on Python floats "
           f"({c['ops'] / rnea['ops']:.1f}x the {rnea['ops']} of `rnea`: forward mode carries, per body, the "
           f"derivatives by every joint it depends on). Run bare on lists it takes {us(c['t_single'])} us, "
           f"{per_op * 1e9:.0f} ns per operation: the cost of one bytecode float operation of the interpreter.",
           f"- The public call adds {us(c['t_ours'] - c['t_single'])} us (checking the arrays, the list "
           "conversions, the (2, n, n) result array).",
           f"- For scale: one `rne.rnea` call takes {us(rnea['ours'])} us and `pin.rnea` {us(rnea['pin'])} us; "
           f"`pin.computeRNEADerivatives` {us(c['t_pin'])} us. Matching 2x Pinocchio "
           f"({us(2 * c['t_pin'])} us) on the pure-Python path would need a kernel of about "
           f"{int(2 * c['t_pin'] / per_op)} operations at that rate, {2 * c['t_pin'] / per_op / rnea['ops']:.1f}x "
           "those of `rnea` itself, where forward mode needs "
           f"{c['ops'] / rnea['ops']:.1f}x (Pinocchio's own derivatives cost it {c['t_pin'] / rnea['pin']:.1f}x "
           "its `rnea`): out of reach for a derivative algorithm executed by the interpreter. That target belongs "
           "to the compiled tier, "
           "which runs these same kernels (the kinds `rnea_derivatives` and `fd_derivatives`).", ""]
    md += [f"## A batch of N = {b['N']} states [us per state]", ""]
    md.append(table(["rne, one batched call", "Pinocchio, Python loop", "rne, Python loop of one-state calls",
                     "batch vs Pinocchio loop", "batch vs rne loop"],
                    [[f"{b['batch'] * 1e6:.3g}", f"{b['pin'] * 1e6:.3g}", f"{b['loop'] * 1e6:.3g}",
                      f"{b['pin'] / b['batch']:.1f}x", f"{b['loop'] / b['batch']:.1f}x"]]))
    md += ["", "The batch runs the same kernel on NumPy rows (structure of arrays), in chunks of "
           "`rne._checks.CHUNK` states; Pinocchio has no batch call, so its numbers are the loop its users write "
           "(configurations converted beforehand, not timed).", ""]
    md += ["## Targets", ""]
    md.append(table(["target", "measured", "met"], [
        ["one call <= 2x `pin.computeRNEADerivatives` (pure Python)", f"{c['t_ours'] / c['t_pin']:.1f}x",
         "yes" if c["t_ours"] <= 2 * c["t_pin"] else "no"],
        ["batch N = 1e4 >= 3x a Python loop of one-state `rnea_derivatives`", f"{b['loop'] / b['batch']:.1f}x",
         "yes" if b["loop"] >= 3 * b["batch"] else "no"],
        ["batch N = 1e4 >= 3x a Python loop of `pin.computeRNEADerivatives`", f"{b['pin'] / b['batch']:.1f}x",
         "yes" if b["pin"] >= 3 * b["batch"] else "no"],
    ]))
    md += ["", "## Agreement with Pinocchio (same states, largest error relative to the largest entry)", ""]
    md.append(table(["dtau/dq", "dtau/dqd", "dqdd/dq", "dqdd/dqd", "dqdd/dtau"], [[f"{w:.1e}" for w in worst]]))
    text = "\n".join(md) + "\n"
    print(text)
    path = write("derivatives.md", text, args.out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
