"""Exact derivatives of the dynamics: rne against Pinocchio's analytical ones, UR5.

Measures, in one run with the calls interleaved (minimum over repeats):

* one call: ``rne.rnea_derivatives`` / ``rne.forward_dynamics_derivatives``
  on the pure path (the generated kernel on Python floats), the bare kernel on
  lists, the reference path (``kernel=False``) and the compiled tier (where
  numba is installed), against ``pin.computeRNEADerivatives`` /
  ``pin.computeABADerivatives`` called from Python; and where the time goes
  (operations of the kernel, cost per operation);
* a batch of N = 10^4 states in one call (pure; compiled on 1 and 2 threads)
  against a Python loop of Pinocchio's calls and a Python loop of rne's
  one-state calls;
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
from common import (Pure, backend, best, compiled_model, machine, pinocchio_model, pure_model, table, threads, tier,  # noqa: E402
                    us, write)
from rne.codegen import cache  # noqa: E402
from rne.urdf import pinocchio_configuration  # noqa: E402

KINDS = ["rnea_derivatives", "fd_derivatives"]


def one_call(model, pm, fast, repeat):
    """One state: rne pure (default, bare kernel, reference) and compiled against Pinocchio, interleaved."""
    import pinocchio as pin

    rng = np.random.default_rng(1)
    q, qd, x = rng.uniform(-2, 2, (3, model.n))
    pq = pinocchio_configuration(pm, q)
    d = pm.createData()
    pure = pure_model(model)
    store = cache.of(pure)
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
        fns = [lambda: theirs(pm, d, pq, qd, x), Pure(lambda: ours(pure, q, qd, x)), lambda: single(*lists),
               lambda: ours(pure, q, qd, x, kernel=False)]
        if fast is not None:
            fns.append(lambda: ours(fast, q, qd, x))
        t = best(fns, number=2000, repeat=repeat)
        rows.append(dict(name=ours.__name__, pin=label, t_pin=t[0], t_ours=t[1], t_single=t[2], t_ref=t[3],
                         t_fast=t[4] if fast is not None else None, ops=kern.ops, generated=generated))
    t_rnea_pin, t_rnea = best([lambda: pin.rnea(pm, d, pq, qd, x), Pure(lambda: rne.rnea(pure, q, qd, x))],
                              number=5000, repeat=repeat)
    return rows, dict(pin=t_rnea_pin, ours=t_rnea, ops=store.get("rnea").ops)


def batch(model, pm, fast, N, repeat):
    """N states in one call (pure; compiled on 1 and 2 threads) against Python loops of one-state calls."""
    import pinocchio as pin

    rng = np.random.default_rng(2)
    q, qd, x = rng.uniform(-2, 2, (3, N, model.n))
    pq = [pinocchio_configuration(pm, s) for s in q]
    d = pm.createData()
    pure = pure_model(model)
    few = max(N // 20, 1)                    # the loop of one-state rne calls: timed on a part, per state

    def pin_loop():
        for a, b, c in zip(pq, qd, x):
            pin.computeRNEADerivatives(pm, d, a, b, c)

    def rne_loop():
        for a, b, c in zip(q[:few], qd[:few], x[:few]):
            rne.rnea_derivatives(pure, a, b, c)

    def on(k):
        def run():
            with threads(k):
                rne.rnea_derivatives(fast, q, qd, x)
        return run

    fns = [Pure(lambda: rne.rnea_derivatives(pure, q, qd, x)), pin_loop, Pure(rne_loop)]
    if fast is not None:
        fns += [on(1), on(2)]
    t = best(fns, number=1, repeat=repeat)
    out = dict(N=N, batch=t[0] / N, pin=t[1] / N, loop=t[2] / few)
    if fast is not None:
        out.update(fast1=t[3] / N, fast2=t[4] / N)
    return out


def agreement(model, pm, states=20):
    """Largest error of each derivative against Pinocchio's, relative to its largest entry."""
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


def met(ok):
    return "yes" if ok else "no"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="seconds-long smoke test (checks the figures are finite)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="output directory")
    args = ap.parse_args(argv)
    repeat, N = (3, 200) if args.quick else (40, 10_000)
    model, pm = pinocchio_model("ur5")
    fast, compile_s = compiled_model(model, KINDS) if tier() else (None, {})
    calls, rnea = one_call(model, pm, fast, repeat)
    b = batch(model, pm, fast, N, 3 if args.quick else 7)
    with backend("numpy"):
        worst = agreement(pure_model(model), pm, 3 if args.quick else 20)
    worst_fast = agreement(fast, pm, 3 if args.quick else 20) if fast is not None else None

    md = ["# Exact derivatives of the dynamics: rne vs Pinocchio (UR5)", ""]
    md += [f"Generated by `benchmarks/bench_derivatives.py{' --quick' if args.quick else ''}`.", ""]
    md += [f"- {line}" for line in machine()] + [""]
    md += ["rne differentiates its one Newton-Euler recursion with forward-mode dual numbers; the generated "
           "kernel is that recursion traced once per model, with the structurally zero derivatives folded away. "
           "*pure*: that kernel on Python floats (one state) and NumPy rows (a batch), as with `RNE_BACKEND=numpy`; "
           "*compiled*: the same kernel compiled by numba (`rne[fast]`, built ahead by `rne.compile`"
           + (": " + ", ".join(f"{k} {v:.1f} s" for k, v in compile_s.items()) + " to build or load"
              if compile_s else "; numba not installed in this run") + "). "
           "Pinocchio's derivatives are hand-derived analytical algorithms in C++. All times are minima over "
           "repeats, rne's and Pinocchio's calls interleaved, on a shared 2-core machine.", ""]
    md += ["## One call [us]", ""]
    md.append(table(["rne function", "pure (default)", "pure, bare kernel on lists", "reference path", "compiled",
                     "Pinocchio", "Pinocchio call", "pure / Pinocchio", "compiled / Pinocchio", "kernel operations",
                     "generated once in [s]"],
                    [[c["name"], us(c["t_ours"]), us(c["t_single"]), us(c["t_ref"]),
                      us(c["t_fast"]) if c["t_fast"] else "-", us(c["t_pin"]), c["pin"],
                      f"{c['t_ours'] / c['t_pin']:.1f}x",
                      f"{c['t_fast'] / c['t_pin']:.2f}x" if c["t_fast"] else "-", c["ops"],
                      f"{c['generated']:.2f}"] for c in calls]))
    c = calls[0]
    per_op = c["t_single"] / c["ops"]
    md += ["", "### Where the time goes on the pure path", "",
           f"- The `rnea_derivatives` kernel is {c['ops']} arithmetic operations on Python floats "
           f"({c['ops'] / rnea['ops']:.1f}x the {rnea['ops']} of `rnea`: forward mode carries, per body, the "
           f"derivatives by every joint it depends on). Run bare on lists it takes {us(c['t_single'])} us, "
           f"{per_op * 1e9:.0f} ns per operation: the cost of one bytecode float operation of the interpreter.",
           f"- The public call adds {us(c['t_ours'] - c['t_single'])} us (checking the arrays, the list "
           "conversions, the (2, n, n) result array).",
           f"- For scale: one pure `rne.rnea` call takes {us(rnea['ours'])} us and `pin.rnea` {us(rnea['pin'])} us; "
           f"`pin.computeRNEADerivatives` {us(c['t_pin'])} us. Matching 2x Pinocchio "
           f"({us(2 * c['t_pin'])} us) on the pure-Python path would need a kernel of about "
           f"{int(2 * c['t_pin'] / per_op)} operations at that rate, {2 * c['t_pin'] / per_op / rnea['ops']:.1f}x "
           "those of `rnea` itself, where forward mode needs "
           f"{c['ops'] / rnea['ops']:.1f}x (Pinocchio's own derivatives cost it {c['t_pin'] / rnea['pin']:.1f}x "
           "its `rnea`): out of reach for a derivative algorithm executed by the interpreter. The compiled "
           "tier runs the same kernel as machine code"
           + (f": {us(c['t_fast'])} us." if c["t_fast"] else "."), ""]
    md += [f"## A batch of N = {b['N']} states [us per state]", ""]
    head = ["pure, one batched call", "compiled, 1 thread", "compiled, 2 threads", "Pinocchio, Python loop",
            "rne pure, Python loop of one-state calls", "pure batch vs Pinocchio loop",
            "compiled (1 thread) vs Pinocchio loop", "compiled (2 threads) vs Pinocchio loop",
            "pure batch vs rne loop"]
    fast1, fast2 = b.get("fast1"), b.get("fast2")
    md.append(table(head, [[us(b["batch"]), us(fast1) if fast1 else "-", us(fast2) if fast2 else "-", us(b["pin"]),
                            us(b["loop"]), f"{b['pin'] / b['batch']:.1f}x",
                            f"{b['pin'] / fast1:.1f}x" if fast1 else "-", f"{b['pin'] / fast2:.1f}x" if fast2 else "-",
                            f"{b['loop'] / b['batch']:.1f}x"]]))
    md += ["", "The pure batch runs the kernel on NumPy rows (structure of arrays), in chunks of "
           "`rne._checks.CHUNK` states; the compiled one runs it state by state in machine code, over numba's "
           "threads. Pinocchio has no batch call, so its numbers are the loop its users write (configurations "
           "converted beforehand, not timed).", ""]
    md += ["## Targets", ""]
    rows = [["one call <= 2x `pin.computeRNEADerivatives` (pure Python)", f"{c['t_ours'] / c['t_pin']:.1f}x",
             met(c["t_ours"] <= 2 * c["t_pin"])]]
    if c["t_fast"]:
        rows.append(["one call <= 1x `pin.computeRNEADerivatives` (compiled)", f"{c['t_fast'] / c['t_pin']:.2f}x",
                     met(c["t_fast"] <= c["t_pin"])])
    rows += [["batch N = 1e4 >= 3x a Python loop of one-state `rnea_derivatives` (pure)",
              f"{b['loop'] / b['batch']:.1f}x", met(b["loop"] >= 3 * b["batch"])],
             ["batch N = 1e4 >= 3x a Python loop of `pin.computeRNEADerivatives` (pure)",
              f"{b['pin'] / b['batch']:.1f}x", met(b["pin"] >= 3 * b["batch"])]]
    if fast1:
        rows += [["batch N = 1e4 >= 10x a Python loop of `pin.computeRNEADerivatives` (compiled, both cores: "
                  "the default)", f"{b['pin'] / fast2:.1f}x", met(b["pin"] >= 10 * fast2)],
                 ["the same on one thread", f"{b['pin'] / fast1:.1f}x", met(b["pin"] >= 10 * fast1)]]
    md.append(table(["target", "measured", "met"], rows))
    md += ["", "## Agreement with Pinocchio (same states, largest error relative to the largest entry)", ""]
    labels = ["dtau/dq", "dtau/dqd", "dqdd/dq", "dqdd/dqd", "dqdd/dtau"]
    md.append(table(["path", *labels], [["pure", *(f"{w:.1e}" for w in worst)]]
                    + ([["compiled", *(f"{w:.1e}" for w in worst_fast)]] if worst_fast is not None else [])))
    text = "\n".join(md) + "\n"
    print(text)
    path = write("derivatives.md", text, args.out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
