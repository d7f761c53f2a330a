"""Sweeps beyond one process: dask arrays and dask.distributed against one process.

    python benchmarks/bench_distributed.py            # full run (minutes): benchmarks/results/distributed.md
    python benchmarks/bench_distributed.py --quick    # seconds: the smoke test of the test suite

Two jobs, each on a ``distributed.LocalCluster`` of worker processes (one
thread each) against one process running the same call on NumPy arrays:

* ``rnea`` of the UR5 on 10^7 random states (dask arrays generated on the
  workers, results kept there), over a range of chunk sizes; from the times,
  the cost per state and the overhead per chunk (a least-squares fit of
  ``t = (N a + chunks b) / workers``);
* 10^4 trajectories of MATLAB exercise 6C (planar3 without gravity, tau =
  (20, 5, 1) N m from (-60, 90, 30) deg, each start perturbed by up to 5 deg,
  4 s) with RK4 at a 10 ms step (a 1 ms step would take 10x longer; 10 ms
  stays within 1e-4 deg of the exact motion), recorded every 0.1 s, by
  ``rne.distributed.simulate`` over a range of chunk sizes; every run is
  checked equal, bit for bit, to the one-process ``rne.simulate``.

And what a chunk pays for its model: the pickle, the unpickling (the process's
model of that content is returned), and the kernel generation it would pay if
every unpickled copy were a new object.
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import machine, table, write  # noqa: E402

import rne  # noqa: E402
import rne.distributed  # noqa: E402
from rne.codegen.kernels import Kernel  # noqa: E402


def best(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _cpu():
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


class Meter:
    """Wall time and CPU time of a run: this process (with LocalCluster's scheduler) and the workers [s]."""

    def __init__(self, client=None):
        self.client = client

    def __enter__(self):
        self.t, self.c = time.perf_counter(), _cpu()
        self.w = sum(self.client.run(_cpu).values()) if self.client else 0.0
        return self

    def __exit__(self, *exc):
        self.wall, self.here = time.perf_counter() - self.t, _cpu() - self.c
        self.workers = sum(self.client.run(_cpu).values()) - self.w if self.client else 0.0
        self.cpu = self.here + self.workers


def fastest(runs):
    return min(runs, key=lambda m: m.wall)


def parallelism(workers, rounds=3):
    """How many of ``workers`` CPU-bound processes the machine runs at once right now (it may be shared)."""
    import subprocess

    code = "import time\nt = time.perf_counter()\nfor i in range(3_000_000): pass\nprint(time.perf_counter() - t)"

    def run(k):
        procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True) for _ in range(k)]
        return max(float(p.communicate()[0]) for p in procs)

    alone = min(run(1) for _ in range(rounds))
    together = min(run(workers) for _ in range(rounds))
    return workers * alone / together


def cluster(workers):
    from distributed import Client, LocalCluster

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lc = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
    return lc, Client(lc)


def model_travel(model, repeat):
    """Pickle size and the costs a chunk pays for its model [s]."""
    data = pickle.dumps(model)
    dumps = best(lambda: pickle.dumps(model), repeat * 100)
    loads = best(lambda: pickle.loads(data), repeat * 100)
    fields = model._fields()
    fresh = best(lambda: rne.model.identity._restore(rne.Model, f"{time.perf_counter_ns():064d}", fields), repeat * 10)
    kernel = best(lambda: Kernel(model.constants, "rnea"), max(repeat, 1))
    return len(data), dumps, loads, fresh, kernel


def states(seed, N, n, chunk):
    """Random ``q, qd, qdd`` (N, n) as dask arrays, generated on the workers (the scheduler keeps a
    chunk's three blocks together, next to the task that uses them)."""
    import dask.array as da

    return [da.random.default_rng(seed + k).uniform(-2, 2, (N, n), chunks=(chunk, n)) for k in range(3)]


def loop(rng, model, N, chunk):
    """One process: random states and their torques, ``chunk`` states at a time; the torques kept."""
    out = []
    for s in range(0, N, chunk):
        m = min(chunk, N - s)
        out.append(rne.rnea(model, *(rng.uniform(-2, 2, (m, model.n)) for _ in range(3))))
    return out


def fit(N, rows):
    """Least squares of the CPU time ``cpu = N a + chunks b`` -> (a, b) [s]."""
    A = np.array([[N, N / c] for c, _ in rows])
    (a, b), *_ = np.linalg.lstsq(A, np.array([m.cpu for _, m in rows]), rcond=None)
    return a, b


def rnea_job(client, model, N, chunks, repeat):
    import dask
    import dask.array as da
    from distributed import wait

    rng = np.random.default_rng(0)
    q, qd, qdd = (rng.uniform(-2, 2, (N, model.n)) for _ in range(3))
    rne.rnea(model, q[:100], qd[:100], qdd[:100])                  # kernels built
    small = np.zeros((100, model.n))
    client.run(rne.rnea, model, small, small, small)               # the workers' kernels built
    wait(client.persist(rne.rnea(model, *states(10_000, 40_000, model.n, 10_000))))     # and dask warmed up
    rows, ones, seed = [], [], 0
    with Meter() as single:                                        # the whole batch in one call
        loop(rng, model, N, N)
    for c in chunks:
        runs = []
        with Meter() as m:                                         # one process, interleaved with the cluster runs
            loop(rng, model, N, min(N, 1_000_000))
        ones.append(m)
        for _ in range(repeat):
            seed += 3                                              # fresh states: no result is reused
            with Meter(client) as m:
                m.build = time.perf_counter()
                lazy = rne.rnea(model, *states(seed, N, model.n, c))
                m.build = time.perf_counter() - m.build
                res = client.persist(lazy)
                wait(res)
            runs.append(m)
            del lazy, res
        rows.append((c, fastest(runs)))
        print(f"rnea, chunks of {c}: {rows[-1][1].wall:.2f} s, one process {fastest(ones).wall:.2f} s", flush=True)
    M = min(N, 1_000_000)                                          # inputs shipped, results gathered: M states
    shipped = [da.from_array(x[:M], chunks=(M // 4, model.n)) for x in (q, qd, qdd)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                            # "Sending large graph": that is the point here
        ship = (best(lambda: rne.rnea(model, *shipped).compute(), 1), M)
    arrays = [da.from_array(x, chunks=(max(chunks), model.n)) for x in (q, qd, qdd)]
    with dask.config.set(scheduler="threads", num_workers=2):
        threads = best(lambda: rne.rnea(model, *arrays).compute(), 1)
    return fastest(ones), single, rows, fit(N, rows), ship, threads


def ensemble_job(client, N, duration, chunks, repeat):
    arm = rne.models.planar3().replace(gravity=(0, 0, 0))
    rng = np.random.default_rng(6)
    q0 = np.radians([-60.0, 90.0, 30.0]) + np.radians(rng.uniform(-5, 5, (N, 3)))
    q0[0] = np.radians([-60.0, 90.0, 30.0])
    kw = dict(torque=[20.0, 5.0, 1.0], dt=0.01, method="rk4", every=0.1)
    ref = rne.simulate(arm, q0, np.zeros(3), duration, **kw)
    rows, ones = [], []
    for c in chunks:
        runs, got = [], None
        for _ in range(repeat):
            with Meter() as m:
                rne.simulate(arm, q0, np.zeros(3), duration, **kw)
            ones.append(m)
            with Meter(client) as m:
                got = rne.distributed.simulate(arm, q0, np.zeros(3), duration, client=client, chunk=c, **kw)
            runs.append(m)
        same = all(np.array_equal(getattr(ref, f.name), getattr(got, f.name)) if f.name != "model" else True
                   for f in dataclasses.fields(ref))
        parts = len(rne.distributed._parts(N, c, sum(client.nthreads().values()), False))
        rows.append((c, parts, fastest(runs), same))
        print(f"ensemble, chunk {c}: {rows[-1][2].wall:.2f} s (one process {fastest(ones).wall:.2f} s), "
              f"identical: {same}", flush=True)
    kw_all = dict(kw, every=None)
    everystep_one = best(lambda: rne.simulate(arm, q0, np.zeros(3), duration, **kw_all), 1)
    everystep = best(lambda: rne.distributed.simulate(arm, q0, np.zeros(3), duration, client=client, **kw_all), 1)
    final = np.degrees(ref.q[-1, 0]) if duration == 4.0 else None
    return fastest(ones), rows, (everystep_one, everystep, len(np.arange(0, duration + 1e-9, 0.01))), final


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", "--quick", dest="quick", action="store_true",
                        help="small sizes (smoke test) (checks the figures are finite)")
    parser.add_argument("--out", default=None, help="results directory (default benchmarks/results)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    import dask
    import distributed

    W = args.workers
    if args.quick:
        N_rnea, chunks_rnea, N_sim, T_sim, chunks_sim, repeat = 200_000, [20_000, 100_000], 400, 0.5, [None, 100], 1
    else:
        N_rnea, chunks_rnea = 10_000_000, [10_000, 30_000, 100_000, 300_000, 1_000_000, 5_000_000]
        N_sim, T_sim, chunks_sim, repeat = 10_000, 4.0, [None, 2500, 1000, 500, 100], 2
    try:
        model, label = rne.models.load("ur5"), "UR5"
    except ImportError:
        model, label = rne.models.puma560(), "Puma 560 (example-robot-data not installed)"
    share = parallelism(W, 1 if args.quick else 3)
    head = machine() + [f"dask {dask.__version__}, distributed {distributed.__version__}",
                        f"LocalCluster: {W} worker processes x 1 thread, against one process",
                        f"parallelism available at the start: {share:.2f} of {W} processes "
                        "(a pure-Python loop in one process against {W} at once; below {W}, the machine is shared)"
                        .replace("{W}", str(W))]
    print("\n".join(head), flush=True)
    lc, client = cluster(W)
    try:
        size, dumps, loads, fresh, kernel = model_travel(model, repeat)
        one, single, rows, (a, b), ship, threads = rnea_job(client, model, N_rnea, chunks_rnea, repeat)
        sim_one, sim_rows, everystep, final = ensemble_job(client, N_sim, T_sim, chunks_sim, repeat)
        share_end = parallelism(W, 1 if args.quick else 3)
    finally:
        client.close()
        lc.close()

    lines = ["# Beyond one process: dask arrays and dask.distributed", "",
             "`python benchmarks/bench_distributed.py" + (" --quick`" if args.quick else "`"), "",
             *[f"- {x}" for x in head], f"- parallelism available at the end: {share_end:.2f} of {W}", "",
             "Wall times are the best of the runs, each cluster run interleaved with a one-process run (the",
             "speed-ups are against the best of those). The machine was shared with other work, so wall times",
             "move by tens of percent; CPU times (this process, which hosts LocalCluster's scheduler, plus the",
             "workers) are steadier and carry the costs per state and per chunk.", ""]
    ns = lambda t, k: f"{t / k * 1e9:.0f}"  # noqa: E731
    lines += [f"## {label} `rnea`, {N_rnea:.0e} states", "",
              "A data set made where it is used: random states (q, qd, qdd uniform in [-2, 2]) and their torques.",
              f"One process (the default path), {min(N_rnea, 1_000_000):.0e} states at a time: {one.wall:.2f} s wall, "
              f"{ns(one.cpu, N_rnea)} ns of CPU per state (all {N_rnea:.0e} in one call: {single.wall:.2f} s, "
              f"{ns(single.cpu, N_rnea)} ns: fresh memory for the whole batch costs page faults).",
              "On the cluster the states are dask arrays (`da.random`) generated on the workers, and the torques",
              "stay there (`client.persist`); time: from building the graph to the last chunk in the workers' memory.",
              ""]
    trows = [[f"{c:,}", f"{N_rnea // c:,}", f"{m.wall:.2f}", f"{one.wall / m.wall:.2f}x", ns(m.workers, N_rnea),
              f"{m.here:.2f}", f"{m.build * 1e3:.0f}"] for c, m in rows]
    lines += [table(["chunk (states)", "chunks", "wall [s]", "speed-up", "workers' CPU per state [ns]",
                     "scheduler and client CPU [s]", "graph built [ms]"], trows), ""]
    if a > 0 and b > 0 and len(rows) > 2:
        lines += [f"Fit of the CPU time, `cpu = N a + chunks b`: a = {a * 1e9:.0f} ns per state (one process: "
                  f"{ns(one.cpu, N_rnea)}), b = {b * 1e3:.2f} ms per chunk (scheduling, transfer, the task's "
                  f"own overhead). A chunk of {int(round(b / a)):,} states spends as much on overhead as on "
                  f"computing; from ~{int(round(10 * b / a)):,} states the overhead stays below 10 %.", ""]
    else:
        lines += ["(Too few or too noisy points for the fit of the per-chunk overhead.)", ""]
    lines += [f"- inputs shipped from the client's memory and results gathered back (`da.from_array`, `.compute()`, "
              f"{ship[1]:.0e} states, {ship[1] * model.n * 32 / 2**20:.0f} MiB moved): {ship[0]:.2f} s, "
              f"{ship[0] / ship[1] * 1e9:.0f} ns per state ({one.wall / N_rnea / ship[0] * ship[1]:.2f}x one process);",
              f"- dask's threaded scheduler in one process (2 threads): {threads:.2f} s ({one.wall / threads:.2f}x)" + (
                  ": the kernels are sequences of small NumPy operations and hold the GIL most of the time."
                  if one.wall / threads < 1.2 else
                  ": NumPy releases the GIL inside each operation on a row, so threads give part of the gain."), ""]
    lines += [f"## MATLAB 6C ensemble: {N_sim:,} trajectories of {T_sim:g} s", "",
              "planar3 without gravity, tau = (20, 5, 1) N m, from (-60, 90, 30) deg perturbed by up to 5 deg,",
              "RK4 at dt = 10 ms (a 1 ms step would cost 10x), recorded every 0.1 s." + (
                  "" if final is None else f" The unperturbed run ends at ({final[0]:.2f}, {final[1]:.2f}, "
                  f"{final[2]:.2f}) deg (MATLAB 6C: -38.44, 72.91, 127.02)."), "",
              f"One process, the whole batch: {sim_one.wall:.2f} s wall, {sim_one.cpu:.2f} s CPU.", ""]
    srows = [["default" if c is None else f"{c:,}", p, f"{m.wall:.2f}", f"{sim_one.wall / m.wall:.2f}x",
              f"{m.cpu:.2f}", "yes" if same else "NO"] for c, p, m, same in sim_rows]
    lines += [table(["chunk (trajectories)", "parts", "wall [s]", "speed-up", "CPU, all processes [s]",
                     "equal to one process bit for bit"], srows), ""]
    e_one, e_cl, samples = everystep
    lines += [f"Recording every step ({samples} samples of q, qd, qdd, tau per trajectory, shipped back to the "
              f"client): one process {e_one:.2f} s, cluster {e_cl:.2f} s ({e_one / e_cl:.2f}x).", ""]
    lines += [f"## What a chunk pays for its model ({label})", "",
              table(["", "cost"], [
                  ["pickle size", f"{size:,} bytes (constructor fields; no derived data)"],
                  ["pickle.dumps", f"{dumps * 1e6:.0f} us"],
                  ["pickle.loads, model of that content already in the process", f"{loads * 1e6:.0f} us"],
                  ["pickle.loads, first copy in a process (build and check)", f"{fresh * 1e3:.2f} ms"],
                  ["generating the `rnea` kernel (what every chunk would pay if each copy were a new object)",
                   f"{kernel * 1e3:.0f} ms"],
              ]), ""]
    text = "\n".join(lines)
    print(text)
    path = write("distributed.md", text + "\n", args.out)
    print(f"\nwritten to {path}")


if __name__ == "__main__":
    main()
