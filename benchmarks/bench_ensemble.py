"""Ensembles of simulations: rne (pure and compiled) against MuJoCo's rollout.

256 runs of MATLAB exercise 6C -- the planar 3R arm without gravity under the
constant torque (20, 5, 1) N m, from (-60, 90, 30) deg plus a different small
offset per run, 4 s of RK4 with 1 ms steps, every step recorded -- as one
``rne.simulate`` call on a batch of initial states:

* compiled, vectorized across runs: one compiled call per core, each running
  its share of the runs in blocks of 8, the step on 8 runs per instruction
  (``rne.compile(model, "ensemble")``; every step recorded, and recording
  only the start and the end);
* compiled, scalar step: the same calls with one run per step call (what
  ensembles ran before the vectorized step, and what they run until it pays
  its compile), timed interleaved with the vectorized one;
* pure: the generated step on NumPy rows, all runs at once;
* the compiled runs one by one (the scalar ensemble must equal them to the bit,
  the vectorized one to round-off);
* MuJoCo's ``mujoco.rollout`` on the same arm written as MJCF (RK4, same
  step), with one thread and with as many threads as rne uses.

Reports wall times (minimum over repeats), ratios and the largest difference
in joint angles between rne and MuJoCo over all runs and steps.  Writes
``ensemble.md`` into ``benchmarks/results/`` (or ``--out``); ``--quick`` is a
smoke run.

    python benchmarks/bench_ensemble.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import RESULTS, backend, machine, pure_model, run_with_own_cache, table, tier, write  # noqa: E402

import rne  # noqa: E402

TAU = np.array([20.0, 5.0, 1.0])
Q0 = np.radians([-60.0, 90.0, 30.0])
CORES = os.cpu_count() or 1


def arm():
    """MATLAB 6C's arm: planar3 without gravity."""
    return rne.models.planar3().replace(gravity=(0.0, 0.0, 0.0))


def initial(N, seed=0):
    return Q0 + np.random.default_rng(seed).normal(0.0, 0.01, (N, 3))


def mjcf(model):
    """The same arm for MuJoCo: hinges about z, link i's mass at mid-link, Izz about its centre.

    MuJoCo wants a positive inertia about every axis: the bars' Ixx = 0 is
    given as 1e-6 Izz, which planar motion about z never feels.
    """
    L, m, Izz = (4.0, 3.0, 2.0), model.mass, [float(I[2, 2]) for I in model.link_inertia]

    def body(i):
        pos = "0 0 0" if i == 0 else f"{L[i - 1]} 0 0"
        inner = body(i + 1) if i < 2 else ""
        return (f'<body pos="{pos}"><joint name="j{i}" type="hinge" axis="0 0 1"/>'
                f'<inertial pos="{L[i] / 2} 0 0" mass="{m[i]}" diaginertia="{Izz[i] * 1e-6} {Izz[i]} {Izz[i]}"/>'
                f"{inner}</body>")

    actuators = "".join(f'<motor joint="j{i}" gear="1"/>' for i in range(3))
    return (f'<mujoco><option timestep="0.001" integrator="RK4" gravity="0 0 0">'
            f'<flag contact="disable" constraint="disable"/></option>'
            f"<worldbody>{body(0)}</worldbody><actuator>{actuators}</actuator></mujoco>")


def mujoco_runs(model, q0, steps):
    """``run(threads) -> q (N, steps + 1, 3)``: MuJoCo's rollout of the ensemble; None without MuJoCo."""
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return None
    mj = mujoco.MjModel.from_xml_string(mjcf(model))
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(mj)
    init = np.empty((len(q0), mujoco.mj_stateSize(mj, spec)))
    for j, q in enumerate(q0):
        mujoco.mj_resetData(mj, data)
        data.qpos[:] = q
        mujoco.mj_getState(mj, data, init[j], spec)
    ctrl = np.tile(TAU, (len(q0), steps, 1))
    pools = {}

    def run(threads):
        datas = pools.setdefault(threads, [mujoco.MjData(mj) for _ in range(threads)])
        state, _ = rollout.rollout(mj, datas, init, ctrl)
        return np.concatenate([q0[:, None, :], state[:, :, 1:4]], axis=1)      # state: time, qpos, qvel ...

    return run


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def interleaved(fns, repeat):
    """``{label: (best time, result)}`` of each function, the runs alternated (a busy hour slows both alike)."""
    out = {label: (np.inf, None) for label in fns}
    for _ in range(repeat):
        for label, fn in fns.items():
            t, q = best(fn, 1)
            out[label] = (min(out[label][0], t), q)
    return out


@contextlib.contextmanager
def scalar_step():
    """Ensembles on the scalar compiled step (the vectorized step's threshold moved past any ensemble)."""
    from rne.codegen import policy

    saved = policy.LANES_MIN
    policy.LANES_MIN = 10**9
    try:
        yield
    finally:
        policy.LANES_MIN = saved


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="a smoke run: 32 runs of 0.1 s (checks the figures are finite)")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    N, duration, h = (32, 0.1, 1e-3) if args.quick else (256, 4.0, 1e-3)
    repeat = 1 if args.quick else 7
    steps = int(round(duration / h))
    model, q0 = arm(), initial(N)
    qd0 = np.zeros_like(q0)

    def simulate(m, q, qd, every=h):
        return rne.simulate(m, q, qd, duration, torque=TAU, dt=h, method="rk4", every=every).q

    res = {}
    pure = pure_model(model)
    with backend("numpy"):
        res["pure"] = best(lambda: simulate(pure, q0, qd0), repeat)
    compile_seconds = None
    if tier():
        with backend("numba"):                    # the compiled step and loop built now, not inside a timing
            simulate(model, q0[:2], qd0[:2])
        compile_seconds = rne.compile(model, "ensemble", method="rk4")["ensemble"]["seconds"]

        def scalar(every=h):
            with scalar_step():
                return simulate(model, q0, qd0, every)

        res.update(interleaved({"compiled, vectorized across runs": lambda: simulate(model, q0, qd0),
                                "compiled, scalar step": scalar}, repeat))
        res.update(interleaved({"compiled, vectorized, recording only the start and the end":
                                lambda: simulate(model, q0, qd0, every=duration),
                                "compiled, scalar step, recording only the start and the end":
                                lambda: scalar(every=duration)}, repeat))
        serial = best(lambda: np.stack([simulate(model, q, qd) for q, qd in zip(q0, qd0)], axis=1), repeat)
        res["compiled, one run per call"] = serial
    run = mujoco_runs(model, q0, steps)
    if run is not None:
        for threads in sorted({1, CORES}):
            run(threads)
            res[f"MuJoCo rollout, {threads} thread{'s' if threads > 1 else ''}"] = best(lambda: run(threads), repeat)

    ref = res.get("compiled, scalar step", res["pure"])[1]                        # (steps + 1, N, 3)
    lines = ["# Ensembles: rne against MuJoCo's rollout", "",
             f"Measured {time.strftime('%Y-%m-%d')}" + (" (a --quick run: reduced sizes)" if args.quick else "") + ".",
             "", *(f"- {line}" for line in machine()),
             f"- {N} runs of MATLAB 6C (planar3, no gravity, tau = (20, 5, 1) N m, q0 = (-60, 90, 30) deg plus "
             f"N(0, 0.01 rad) per run), {duration:g} s of RK4 with dt = {h * 1e3:g} ms, every step recorded; "
             f"rne compiled spreads the runs over {CORES} threads", "",
             "Reproduce: `python benchmarks/bench_ensemble.py`.", ""]
    rows = []
    base = res.get("MuJoCo rollout, %d threads" % CORES if CORES > 1 else "MuJoCo rollout, 1 thread")
    for label, (t, q) in res.items():
        q = q if not label.startswith("MuJoCo") else np.swapaxes(q, 0, 1)
        diff = float(np.max(np.abs(q - (ref[[0, -1]] if len(q) == 2 else ref))))
        rows.append([label, f"{t:.3f}", f"{t / N * 1e3:.2f}", f"{base[0] / t:.1f}x" if base else "-",
                     f"{diff:.1e}"])
    lines += [table(["run", "wall [s]", "per run [ms]", "MuJoCo (same threads) / this",
                     "max |q - q_scalar| [rad]"], rows), ""]
    if tier():
        same = np.array_equal(res["compiled, scalar step"][1], res["compiled, one run per call"][1])
        vec, old = res["compiled, vectorized across runs"][0], res["compiled, scalar step"][0]
        vec_end = res["compiled, vectorized, recording only the start and the end"][0]
        old_end = res["compiled, scalar step, recording only the start and the end"][0]
        lines += [f"The vectorized step: {old / vec:.2f}x the scalar step's ensemble with every step recorded, "
                  f"{old_end / vec_end:.2f}x recording only the start and the end (target: at least 2x); compiling "
                  f"it (`rne.compile(model, 'ensemble')`, after the scalar step, this run's own cold cache) took "
                  f"{compile_seconds:.1f} s, once per model and method: the policy takes it by itself once the "
                  "scalar step's ensembles have spent about 1.5 times that.", "",
                  f"The scalar ensemble equals the runs one by one {'to the bit' if same else 'NOT to the bit'}; the "
                  "vectorized one (its multiply-adds fused) and the pure path (all runs at once on NumPy rows) agree "
                  "to the printed difference. Recording every step "
                  f"writes {N * (steps + 1) * 14 * 8 / 2**20:.0f} MiB of fresh memory per call (MuJoCo's rollout "
                  "records every step too); the run that records only the start and the end shows the cost of the "
                  "steps alone (its difference column compares those two records).", ""]
    text = "\n".join(lines)
    path = write("ensemble.md", text, args.out)
    print(text)
    print(f"written: {path}")
    return 0


if __name__ == "__main__":
    run_with_own_cache(main)
