"""Roofline of the compiled batch kernels: operations per state, ns per state, GFLOP/s and the fraction of peak.

    python benchmarks/bench_roofline.py               # full run, writes benchmarks/results/roofline.md
    python benchmarks/bench_roofline.py --check       # a reduced run: figures finite, the two forms agree
    python benchmarks/bench_roofline.py --crossover   # the batch size from which the vectorized form wins

The machine's peak is measured, not looked up: a loop of independent fused
multiply-adds on 256-bit vectors (``llvm.fma``, twelve accumulators, enough
to cover the latency of two FMA pipes), compiled by numba, on one core and
on all cores (``prange``), float64 and float32.  Each kernel kind (``rnea``,
``mass_matrix`` = ``mass``, ``forward_dynamics`` = ``fd``) of each model is
timed in its two compiled batch forms -- the scalar one (a state per loop
trip, what every batch ran before) and the vectorized one (`lanes`, several
states per instruction) -- interleaved round by round in one process,
minimum over the rounds.  The operation count is the kernel graph's
(``+ - * /``, a sine or cosine each); GFLOP/s is operations per state over
the time per state, and the fraction of peak that over the measured FMA
peak (a fused multiply-add counted as two operations, so a kernel without
any FMA can reach at most half of it).  That count prices a joint angle's
sine and cosine at two operations; the inline pair takes more (`sincos_flops`,
counted in its LLVM IR), so the vectorized form is also scored with each
pair at its own flops -- the share of the peak its arithmetic units do.
Compile times are measured cold in a cache directory of the run's own.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import RESULTS, best, machine, run_with_own_cache, table, threads, tier, write  # noqa: E402

import rne  # noqa: E402
from rne.codegen import cache, modules  # noqa: E402
from rne.codegen.compiled import over_cores  # noqa: E402

KINDS = {"rnea": "rnea", "mass_matrix": "mass", "forward_dynamics": "fd"}
MODELS = ["planar3", "ur5", "panda", "talos_full"]
CORES = os.cpu_count() or 1
DTYPES = (np.float64, np.float32)


# ------------------------------------------------------------------ operation counts
@functools.cache
def sincos_flops(dtype=np.float64):
    """The floating-point operations of one inline sine-and-cosine pair on vector lanes (`rne.codegen.llvm.sincos`),
    counted in the LLVM IR it emits: an addition, subtraction or multiplication one, a fused multiply-add two."""
    import re

    from llvmlite import ir

    from rne.codegen import llvm

    element = ir.DoubleType() if dtype == np.float64 else ir.FloatType()
    fp = ir.VectorType(element, modules.WIDTH[np.dtype(dtype).name])
    fn = ir.Function(ir.Module(), ir.FunctionType(fp, [fp]), "pair")
    builder = ir.IRBuilder(fn.append_basic_block())
    builder.ret(llvm.sincos(builder, fn.args[0], fp, [])[0])             # the IR as written: the cosine's too
    text = str(fn)
    return len(re.findall(r"= (?:fadd|fsub|fmul) ", text)) + 2 * len(re.findall(r"call .*@\"?llvm\.fma", text))


def angle_pairs(kern):
    """The sine and cosine operations of a kernel's graph, and its angles (the pairs `rne.codegen.llvm.sincos`
    writes)."""
    from rne.codegen import llvm
    from rne.codegen.emit import live_nodes

    trig = [kern.graph.nodes[k][1][0] for k in live_nodes(kern.graph, kern.outputs)
            if kern.graph.nodes[k][0] in ("sin", "cos")]
    return len(trig), len({llvm.angle(a) for a in trig})


# ------------------------------------------------------------------ the peak
def fma_peak():
    """``(loop(iterations), parallel(iterations, threads), flops per iteration)`` per dtype: an FMA-bound loop."""
    import numba
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    def make(fp_name, lanes, accumulators=12):
        @intrinsic
        def fma_loop(typingctx, n, mul, add):
            def codegen(context, builder, signature, args):
                element = ir.DoubleType() if fp_name == "f64" else ir.FloatType()
                vec = ir.VectorType(element, lanes)
                symbol = f"llvm.fma.v{lanes}{fp_name}"
                try:
                    fma = builder.module.get_global(symbol)
                except KeyError:
                    fma = ir.Function(builder.module, ir.FunctionType(vec, [vec, vec, vec]), name=symbol)

                def splat(x):                                # a run-time value in every lane: nothing folds
                    x = x if element == ir.DoubleType() else builder.fptrunc(x, element)
                    v = builder.insert_element(ir.Constant(vec, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
                    return builder.shuffle_vector(v, ir.Constant(vec, ir.Undefined),
                                                  ir.Constant(ir.VectorType(ir.IntType(32), lanes), [0] * lanes))
                m, a0 = splat(args[1]), splat(args[2])
                starts = [builder.fadd(a0, ir.Constant(vec, [1e-3 * k] * lanes)) for k in range(accumulators)]
                pre, loop, done = builder.block, builder.append_basic_block("fma_loop"), \
                    builder.append_basic_block("fma_done")
                builder.branch(loop)
                builder.position_at_end(loop)
                i = builder.phi(args[0].type)
                accs = [builder.phi(vec) for _ in range(accumulators)]
                i.add_incoming(ir.Constant(args[0].type, 0), pre)
                for acc, start in zip(accs, starts):
                    acc.add_incoming(start, pre)
                new = [builder.call(fma, [acc, m, a0]) for acc in accs]
                nxt = builder.add(i, ir.Constant(args[0].type, 1))
                i.add_incoming(nxt, loop)
                for acc, b in zip(accs, new):
                    acc.add_incoming(b, loop)
                builder.cbranch(builder.icmp_signed("<", nxt, args[0]), loop, done)
                builder.position_at_end(done)
                total = new[0]
                for b in new[1:]:
                    total = builder.fadd(total, b)
                s = builder.extract_element(total, ir.Constant(ir.IntType(32), 0))
                return s if element == ir.DoubleType() else builder.fpext(s, ir.DoubleType())
            return types.float64(n, mul, add), codegen

        @numba.njit(nogil=True)
        def one(n):
            return fma_loop(n, 0.9999999, 1e-7)

        @numba.njit(nogil=True, parallel=True)
        def parallel(n, k):
            out = np.empty(k)
            for t in numba.prange(k):
                out[t] = fma_loop(n, 0.9999999, 1e-7)
            return out.sum()

        return one, parallel, 2 * lanes * accumulators

    return {np.float64: make("f64", 4), np.float32: make("f32", 8)}


def measure_peak(quick):
    """Peak GFLOP/s by dtype and cores: ``{(dtype, cores): gflops}``."""
    n = 200_000 if quick else 5_000_000
    out = {}
    for dtype, (one, parallel, flops) in fma_peak().items():
        one(10), parallel(10, CORES)
        t = min(_timed(one, n) for _ in range(3 if quick else 7))
        out[dtype, 1] = n * flops / t / 1e9
        with threads(CORES):
            t = min(_timed(parallel, n, CORES) for _ in range(3 if quick else 7))
        out[dtype, CORES] = CORES * n * flops / t / 1e9
    return out


def _timed(fn, *args):
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


# ------------------------------------------------------------------ the kernels
def load(name):
    if name == "planar3":
        return rne.models.planar3()
    from rne.models import robots

    if name not in robots.available():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.models.load(name)


def states(model, N, dtype, seed=0):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2, 2, (N, model.n)).astype(dtype) for _ in range(3)]


class _Moved:
    """A kernel's memory floor: its inputs' groups, sizes and number of results, with (almost) no arithmetic.

    Result ``i`` is the sum of input ``i`` modulo its group's size over the
    groups (no operation with one group), so every input is loaded once the
    kernel has at least as many results as a group has inputs.  Compiled
    like any kernel, its vectorized form does the loads, the transposes and
    the stores of the kernel's own, and little else.
    """

    def __init__(self, kern):
        from rne.codegen.trace import Graph

        self.graph, self.signature, self.size = Graph(), list(kern.signature), kern.size
        groups = [self.graph.input(g, len(kern.graph.inputs[g])) for g in self.signature]
        self.outputs = [sum(grp[i % len(grp)] for grp in groups[1:]) + groups[0][i % len(groups[0])]
                        if len(groups) > 1 else groups[0][i % len(groups[0])] for i in range(self.size)]
        self.ops = len(groups) - 1


def memory_floor(model, kind, dtype):
    """The `_Moved` kernel of a kind, compiled: its ``lanes(*states, out)``."""
    import hashlib

    from rne.codegen.compiled import code_version, compile_kernel

    kern = cache.of(model).get(kind, dtype)
    moved = _Moved(kern)
    key = hashlib.sha256(repr(("memory floor", kern.signature, [len(kern.graph.inputs[g]) for g in kern.signature],
                               kern.size, np.dtype(dtype).str, code_version())).encode()).hexdigest()[:32]
    comp = compile_kernel(moved, key, [True] * len(moved.signature),
                          [len(kern.graph.inputs[g]) for g in kern.signature], dtype, f"{kind} memory floor")
    comp.lanes_compile()
    return comp.lanes


def kernel_runs(model, kind, dtype, N, repeat):
    """Time one kernel's scalar and vectorized batch forms, one core and all cores; check that they agree.

    Returns a dict: ops, compile seconds (the kernel, its vectorized form), ns per state by (form, cores),
    and the largest relative difference of the two forms' results; None when both forms refuse the same state
    (a vanishing pivot: Talos' 44-joint mass matrix in float32).
    """
    store = cache.of(model)
    t0 = time.perf_counter()
    comp = store.compiled(kind, dtype, force=True)
    scalar_compile = time.perf_counter() - t0
    lanes_compile = comp.lanes_compile()
    kern = store.get(kind, dtype)
    args = states(model, N, dtype)[:1 if kind == "mass" else 3]
    out = {form: np.empty((N, kern.size), dtype) for form in ("scalar", "lanes")}
    bad = comp.scalar_rows(*args, out["scalar"]), comp.lanes(*args, out["lanes"])
    assert bad[0] == bad[1], f"the two forms name different bad states: {bad}"
    if bad[0] >= 0:                     # both refuse a state: the factorization's pivot vanished in this dtype
        return None
    scale = max(float(np.abs(out["scalar"]).max()), 1.0)
    diff = float(np.abs(out["lanes"].astype(float) - out["scalar"]).max()) / scale
    par = {form: np.empty((N, kern.size), dtype) for form in ("scalar", "lanes")}
    floor, moved = memory_floor(model, kind, dtype), np.empty((N, kern.size), dtype)
    fns = {("scalar", 1): lambda: comp.scalar_rows(*args, out["scalar"]),
           ("lanes", 1): lambda: comp.lanes(*args, out["lanes"]),
           ("floor", 1): lambda: floor(*args, moved),
           ("scalar", CORES): lambda: over_cores(comp.scalar_rows, (*args, par["scalar"]), 1),
           ("lanes", CORES): lambda: comp.lanes_parallel(*args, par["lanes"])}
    with threads(CORES):
        over_cores(comp.scalar_rows, (*args, par["scalar"]), 1), comp.lanes_parallel(*args, par["lanes"])
        diff = max(diff, float(np.abs(par["lanes"].astype(float) - out["lanes"]).max()) / scale)
        times = best(list(fns.values()), number=50, repeat=repeat, budget=0.02)
    trig, pairs = angle_pairs(kern)
    return {"ops": kern.ops, "flops": kern.ops - trig + pairs * sincos_flops(dtype),
            "compile": (scalar_compile, lanes_compile), "diff": diff,
            "ns": {key: t / N * 1e9 for key, t in zip(fns, times)}}


def crossover(model, sizes, repeat):
    """The scalar and vectorized batch forms of ``rnea`` called directly on ``sizes`` states, interleaved."""
    rne.compile(model, ["rnea"])
    comp = cache.of(model).compiled("rnea")
    comp.lanes_compile()
    rows = []
    for N in sizes:
        args = states(model, N, np.float64)
        a, b = np.empty((N, model.n)), np.empty((N, model.n))
        t_old, t_new = best([lambda: comp.scalar_rows(*args, a), lambda: comp.lanes(*args, b)], number=2000,
                            repeat=repeat, budget=5e-3)
        assert np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
        rows.append([N, f"{t_old * 1e6:.2f}", f"{t_new * 1e6:.2f}", f"{t_old / t_new:.2f}x"])
    return rows


# ------------------------------------------------------------------ the report
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="a reduced run (planar3 and the UR5's rnea, small batches): figures finite, forms agree")
    ap.add_argument("--crossover", action="store_true",
                    help="only the UR5's rnea at growing batch sizes: the scalar batch form against lanes")
    ap.add_argument("--models", nargs="*", default=None, help=f"models (default: {' '.join(MODELS)})")
    ap.add_argument("--large-kinds", nargs="*", default=list(KINDS), choices=list(KINDS),
                    help="the kinds measured on models of more than 20 joints (default: all)")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    print("\n".join(machine()))
    if not tier():
        print("the compiled tier is off (numba missing or RNE_BACKEND=numpy): nothing to measure")
        return 0
    repeat = 3 if args.quick else 9
    if args.crossover:
        rows = crossover(load("ur5") or rne.models.puma560(), [1, 2, 4, 7, 8, 9, 16, 24, 32, 64, 256], repeat)
        print(table(["states", "scalar [us/call]", "lanes [us/call]", "speed-up"], rows))
        return 0
    peak = measure_peak(args.quick)
    names = args.models or (["planar3", "ur5"] if args.quick else MODELS)
    rows, targets, counts, compiles, worst = [], {}, {}, [], 0.0
    for name in names:
        model = load(name)
        if model is None:
            print(f"{name}: not installed (example-robot-data), skipped")
            continue
        N = 256 if args.quick else (1024 if model.n > 20 else 8192)
        for public, kind in KINDS.items():
            skip = (args.quick and name != "planar3" and kind != "rnea") or (model.n > 20 and public not in
                                                                             args.large_kinds)
            if skip:
                continue
            for dtype in DTYPES:
                r = kernel_runs(model, kind, dtype, N, repeat)
                if r is None:
                    print(f"{name} {public} {np.dtype(dtype).name}: a pivot of the random states' mass matrices "
                          "vanishes in this dtype (both forms refuse the same state): not timed", flush=True)
                    continue
                worst = max(worst, r["diff"] / (1e-12 if dtype == np.float64 else 1e-4))
                dname = np.dtype(dtype).name
                compiles.append([name, public, dname, r["ops"], f"{r['compile'][0]:.2f}", f"{r['compile'][1]:.2f}"])
                for cores in sorted({1, CORES}):
                    old, new = r["ns"]["scalar", cores], r["ns"]["lanes", cores]
                    p = peak[dtype, cores]
                    rows.append([name, model.n, public, dname, cores, r["ops"], f"{old:.1f}", f"{new:.1f}",
                                 f"{old / new:.2f}x", f"{r['ops'] / old:.3g}", f"{r['ops'] / new:.3g}",
                                 f"{100 * r['ops'] / old / p:.1f} %", f"{100 * r['ops'] / new / p:.1f} %",
                                 r["flops"], f"{100 * r['flops'] / new / p:.1f} %"])
                    if cores == 1:
                        floor = r["ns"]["floor", 1]
                        rows[-1] += [f"{floor:.1f}", f"{100 * min(1.0, r['ops'] / floor / p):.0f} %"]
                    else:
                        rows[-1] += ["", ""]
                    targets[name, kind, dname, cores] = (old, new)
                    counts[name, kind, dname] = (r["ops"], r["flops"])
                print(rows[-1], flush=True)
        write("roofline.md", report(peak, rows, targets, counts, compiles, N, args.quick), args.out)   # model by model
    if worst >= 1.0:
        raise SystemExit(f"the vectorized and scalar forms disagree beyond rounding ({worst:.2g} x the tolerance)")
    text = report(peak, rows, targets, counts, compiles, N, args.quick)
    path = write("roofline.md", text, args.out)
    print(text)
    print(f"written: {path}")
    return 0


def report(peak, rows, targets, counts, compiles, N, quick):
    p64, p32 = peak[np.float64, 1], peak[np.float32, 1]
    lines = ["# Roofline of the compiled batch kernels: scalar and vectorized across states", "",
             f"Measured {time.strftime('%Y-%m-%d')}" + (" (a --check run: reduced sizes)" if quick else "") + ".", "",
             *(f"- {line}" for line in machine()), "",
             "Reproduce: `python benchmarks/bench_roofline.py` (`--check` for a reduced run, `--crossover` for the "
             "batch size from which the vectorized form wins).", "",
             "## Measured peak (an FMA-bound loop compiled by numba, 256-bit vectors)", "",
             table(["dtype", "1 core [GFLOP/s]", f"{CORES} cores [GFLOP/s]"],
                   [[np.dtype(d).name, f"{peak[d, 1]:.1f}", f"{peak[d, CORES]:.1f}"] for d in DTYPES]), "",
             f"float64 one core: {p64:.1f} GFLOP/s, float32: {p32:.1f} GFLOP/s (a fused multiply-add counts as two).",
             "", "## Per kernel", "",
             "Batches of 8192 states (1024 for models of more than 20 joints), inputs `(N, n)` as the public calls "
             "take them; `scalar` is the batch form of one state per loop trip (what every compiled batch ran "
             f"before), `lanes` the form vectorized across states ({modules.WIDTH['float64']} float64 / "
             f"{modules.WIDTH['float32']} float32 states per block).  Minimum over interleaved rounds.  On a "
             "machine shared with other work the all-cores figures are the least reliable: a parallel region waits "
             "for its slowest thread, and one descheduled thread costs the whole region.", "",
             "`ops/state` counts a sine or a cosine as one operation; `flops/state` counts each joint angle's "
             f"inline sine and cosine at the {sincos_flops(np.float64)} floating-point operations the pair takes in "
             f"float64 ({sincos_flops(np.float32)} in float32), counted in its LLVM IR, and `% peak, by flops` is "
             "the vectorized form's share of the peak so counted: how busy it keeps the arithmetic units.", "",
             "`memory floor` is the time of the same loads and stores with no arithmetic (a kernel of the same "
             "inputs and number of results, each result an input or a sum of one per input array, in the same "
             "vectorized form; LLVM folds the transposes of such copies away, so it is the loads and stores "
             "alone; one core), and `ceiling` the share of the peak the kernel's operations could reach in that "
             "time.", "",
             table(["model", "n", "kind", "dtype", "cores", "ops/state", "scalar [ns/state]", "lanes [ns/state]",
                    "speed-up", "scalar GFLOP/s", "lanes GFLOP/s", "scalar % peak", "lanes % peak",
                    "flops/state", "lanes % peak, by flops", "memory floor [ns/state]", "ceiling % peak"], rows), ""]
    goal = []

    def check(label, old, new, need):
        goal.append([label, f"{old:.1f}", f"{new:.1f}", f"{old / new:.2f}x", f">= {need}x",
                     "yes" if old / new >= need else "no"])

    t = targets
    if ("ur5", "rnea", "float64", 1) in t:
        old, new = t["ur5", "rnea", "float64", 1]
        check("UR5 rnea float64, 1 core: lanes / scalar", old, new, 3)
        for kind in ("rnea", "mass"):
            if ("ur5", kind, "float64", 1) in t:
                new = t["ur5", kind, "float64", 1][1]
                ops, counted = counts["ur5", kind, "float64"]
                for label, count in (("", ops), (f", sine and cosine at their {sincos_flops(np.float64)} flops",
                                                 counted)):
                    share = 100 * count / new / p64
                    goal.append([f"UR5 {kind} float64, 1 core: % of FMA peak{label}", "-", "-", f"{share:.1f} %",
                                 ">= 25 %", "yes" if share >= 25 else "no"])
        if ("ur5", "fd", "float64", 1) in t:
            check("UR5 forward_dynamics float64, 1 core: lanes / scalar", *t["ur5", "fd", "float64", 1], 2)
        if ("ur5", "rnea", "float32", 1) in t:
            new64, new32 = t["ur5", "rnea", "float64", 1][1], t["ur5", "rnea", "float32", 1][1]
            check("UR5 rnea lanes, 1 core: float32 / float64", new64, new32, 1.6)
    for kind in ("rnea", "mass", "fd"):
        if ("talos_full", kind, "float64", 1) in t:
            check(f"Talos (44 joints) {kind} float64, 1 core: lanes / scalar", *t["talos_full", kind, "float64", 1], 2)
    if goal:
        lines += ["## Targets", "", table(["target", "old [ns/state]", "new [ns/state]", "reached", "target", "met"],
                                          goal), ""]
    lines += ["## Compile times [s] (cold, this run's own cache; the machine shared with other work)", "",
              table(["model", "kind", "dtype", "ops", "kernel (scalar forms)", "vectorized form, extra"], compiles), "",
              "The vectorized form is compiled on first use by a batch, where the batches seen have paid for it "
              "(`rne.codegen.policy.lanes_pay`), and cached on disk like the rest of the kernel.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    run_with_own_cache(main)
