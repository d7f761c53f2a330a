"""The torque regressor, parameter sweeps, identification and external wrenches against Pinocchio.

    python benchmarks/bench_identification.py            # full run, writes benchmarks/results/identification.md
    python benchmarks/bench_identification.py --check    # seconds: the smoke test of the test suite (alias --quick)

* ``rne.regressor`` on N = 10^4 random states in one call against a Python loop
  of ``pin.computeJointTorqueRegressor`` (Pinocchio has no batch API), on the
  Puma 560 (through ``rne.urdf.to_pinocchio``) and the UR5 (its URDF), and one
  state against one call;
* a parameter sweep: torques along a trajectory for S parameter sets, by one
  regressor evaluation and ``Y @ Pi`` against ``rnea`` of S models;
* ``rne.identify`` on a Puma trajectory;
* the decompositions of identification (``base_parameters``' QR, ``identify``'s
  pivoted QR and covariance) on the BLAS threads as configured against one
  thread (``rne.identification.BLAS_THREADS``, threadpoolctl), and the
  physically consistent fit (``identify(..., physical=True)``: cvxpy and
  Clarabel), on the Puma 560, the Panda (7 joints) and TALOS (a 44-joint
  tree; full run only);
* ``rnea`` with per-body wrenches ``f_ext`` against ``pin.rnea`` with ``fext``.

The two sides are measured interleaved, best of several rounds (the machine may
be shared), float64.  rne's numbers are those of the path ``rne`` chooses by
default: the generated NumPy-row kernels here, the compiled tier where it is
installed and pays.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import (RESULTS, Pure, backend, compiled_model, machine, pinocchio_model, pure_model, table, tier, us,  # noqa: E402
                    write)

import rne  # noqa: E402
from rne.urdf import pinocchio_configuration, to_pinocchio  # noqa: E402


def robots():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        puma = rne.models.puma560()
        return {"Puma 560": (puma, to_pinocchio(puma)), "UR5": pinocchio_model("ur5")}


def states(model, N, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-2, 2, (N, model.n)), rng.uniform(-2, 2, (N, model.n)), rng.uniform(-3, 3, (N, model.n))


def interleaved(fns, repeat):
    """Best wall time [s] of each callable, the rounds interleaved (a `Pure` one on the pure path)."""
    for f in fns:
        f()                                                      # warm up: kernels, caches
    best = [np.inf] * len(fns)
    for _ in range(repeat):
        for k, f in enumerate(fns):
            t = time.perf_counter()
            f()
            best[k] = min(best[k], time.perf_counter() - t)
    return best


def paths(model, kinds):
    """The model on the pure path, and compiled ahead (None without the compiled tier)."""
    return pure_model(model), (compiled_model(model, kinds)[0] if tier() else None)


def optional(fast, fn):
    """``fn`` timed only where the compiled model exists."""
    return [fn] if fast is not None else []


def ratio(a, b):
    return f"{a / b:.2f}x" if a and b else "-"


def regressor_table(N, repeat):
    import pinocchio as pin

    rows = []
    for label, (model, pm) in robots().items():
        q, qd, qdd = states(model, N)
        d = pm.createData()
        pq = [pinocchio_configuration(pm, x) for x in q]
        pure, fast = paths(model, ["regressor"])
        with backend("numpy"):                                    # the pure model never compiled
            Y = rne.regressor(pure, q, qd, qdd)
        ref = np.array([pin.computeJointTorqueRegressor(pm, d, a, b, c) for a, b, c in zip(pq[:50], qd, qdd)])
        pi_pin = np.concatenate([pm.inertias[j].toDynamicParameters() for j in range(1, pm.njoints)])
        rigid = slice(0, 10 * model.n)                            # Pinocchio's regressor has no armature, no friction
        err = np.max(np.abs(ref @ pi_pin - Y[:50, :, rigid] @ rne.parameters(model)[rigid]))
        if fast is not None:
            err = max(err, np.max(np.abs(ref @ pi_pin - rne.regressor(fast, q[:50], qd[:50], qdd[:50])[..., rigid]
                                         @ rne.parameters(model)[rigid])))
        t = interleaved([Pure(lambda: rne.regressor(pure, q, qd, qdd)),
                         lambda: [pin.computeJointTorqueRegressor(pm, d, a, b, c) for a, b, c in zip(pq, qd, qdd)],
                         *optional(fast, lambda: rne.regressor(fast, q, qd, qdd))], repeat)
        t_rne, t_pin, t_fast = t[0], t[1], (t[2] if fast is not None else None)
        one = [Pure(lambda: [rne.regressor(pure, q[0], qd[0], qdd[0]) for _ in range(200)]),
               lambda: [pin.computeJointTorqueRegressor(pm, d, pq[0], qd[0], qdd[0]) for _ in range(200)],
               *optional(fast, lambda: [rne.regressor(fast, q[0], qd[0], qdd[0]) for _ in range(200)])]
        t1 = [t / 200 for t in interleaved(one, repeat)] + [None]
        ops = rne.codegen.cache.of(pure).get("regressor").ops
        rows.append([label, model.n, Y.shape[-1], ops, us(t_rne / N), us(t_fast / N) if t_fast else "-",
                     us(t_pin / N), ratio(t_pin, t_rne), ratio(t_pin, t_fast), us(t1[0]), us(t1[2]) if t1[2] else "-",
                     us(t1[1]), f"{err:.1e}"])
    return rows


def sweep_table(T, S, repeat):
    model = rne.models.puma560()
    q, qd, qdd = states(model, T)
    rng = np.random.default_rng(1)
    pi = rne.parameters(model)
    Pi = pi * (1 + 0.1 * rng.uniform(-1, 1, (S, pi.size)))        # +-10 %: all physical for this arm
    sets = [model.with_parameters(p) for p in Pi]

    def by_regressor():
        return rne.regressor(model, q, qd, qdd) @ Pi.T           # (T, n, S)

    def by_models():
        return np.stack([rne.rnea(m, q, qd, qdd) for m in sets], axis=-1)

    err = np.max(np.abs(by_regressor() - by_models())) / np.max(np.abs(by_models()))
    t_reg, t_models = interleaved([by_regressor, by_models], repeat)
    return [["Puma 560", T, S, f"{t_reg * 1e3:.3g}", f"{t_models * 1e3:.3g}", f"{t_models / t_reg:.1f}x",
             f"{err:.1e}"]]


def identify_table(T, repeat):
    model = rne.models.puma560()
    t = np.linspace(0, 10, T)[:, None]
    w = 2 * np.pi * 0.1 * np.arange(1, 6)
    a, b = np.random.default_rng(1).normal(0, 0.5, (2, 5, 6)) / w[:, None]

    def fourier(k):
        return (w ** k * np.cos(w * t + k * np.pi / 2)) @ a + (w ** k * np.sin(w * t + k * np.pi / 2)) @ b

    q, qd, qdd = fourier(0), fourier(1), fourier(2)
    tau = rne.rnea(model, q, qd, qdd) + np.random.default_rng(2).normal(0, 0.05, q.shape)
    base = rne.base_parameters(model)
    truth = base.of(rne.parameters(model))
    t_base, t_id = interleaved([lambda: rne.base_parameters(model, seed=1),           # not the cached default
                                lambda: rne.identify(model, q, qd, qdd, tau, base=base)], repeat)
    est = rne.identify(model, q, qd, qdd, tau, base=base)
    return [["Puma 560", T, base.b, f"{t_base * 1e3:.3g}", f"{t_id * 1e3:.3g}", f"{est.cond:.0f}",
             f"{np.max(np.abs(est.values - truth) / est.std):.2f}"]]


def blas_lines():
    """The BLAS libraries loaded and their default threads; the versions of the identify extra."""
    out = []
    try:
        from threadpoolctl import threadpool_info

        libs = sorted({(d["internal_api"], d.get("version") or "?", d["num_threads"]) for d in threadpool_info()
                       if d["user_api"] == "blas"})
        out.append("BLAS: " + "; ".join(f"{api} {v}, {k} threads by default" for api, v, k in libs))
    except ImportError:
        out.append("BLAS: threadpoolctl not installed (the BLAS runs as configured)")
    versions = []
    for mod in ("cvxpy", "clarabel", "threadpoolctl"):
        try:
            versions.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            versions.append(f"{mod} not installed")
    out.append(", ".join(versions))
    return out


def identification_data(model, T, seed=0):
    """Random states within the joint limits and torques with noise of 2 % of each joint's RMS torque."""
    rng = np.random.default_rng(seed)
    lo, hi = model.qlim[:, 0], model.qlim[:, 1]
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    q = lo + (hi - lo) * rng.random((T, model.n))
    qd, qdd = rng.normal(size=(T, model.n)), 3 * rng.normal(size=(T, model.n))
    tau = rne.rnea(model, q, qd, qdd)
    return q, qd, qdd, tau + 0.02 * np.sqrt(np.mean(tau ** 2, axis=0)) * rng.normal(size=tau.shape)


def threads_table(robots_, T, repeat):
    """base_parameters and identify on the configured BLAS threads and on one; the physically consistent fit."""
    import warnings

    from rne import identification

    rows = []
    for label, model in robots_:
        q, qd, qdd, tau = identification_data(model, T)
        base = rne.base_parameters(model)

        def on(threads, fn):
            def run():
                identification.BLAS_THREADS = threads
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", rne.ConditioningWarning)
                        return fn()
                finally:
                    identification.BLAS_THREADS = 1
            return run

        def fit(physical=False):
            return lambda: rne.identify(model, q, qd, qdd, tau, base=base, physical=physical)

        def bases():
            return rne.base_parameters(model, seed=1)                     # not the cached default

        rounds = max(1, repeat if model.n < 20 else min(repeat, 2))
        t_bp_conf, t_bp_one, t_id_conf, t_id_one = interleaved(
            [on(None, bases), on(1, bases), on(None, fit()), on(1, fit())], rounds)
        ls = on(1, fit())()
        (t_phys,) = interleaved([on(1, fit(True))], max(1, min(rounds, 3)))
        est = on(1, fit(True))()
        rows.append([label, model.n, T, base.b, f"{t_bp_conf * 1e3:.4g}", f"{t_bp_one * 1e3:.4g}",
                     ratio(t_bp_conf, t_bp_one), f"{t_id_conf * 1e3:.4g}", f"{t_id_one * 1e3:.4g}",
                     ratio(t_id_conf, t_id_one), f"{t_phys * 1e3:.4g}", f"{est.solver['seconds'] * 1e3:.4g}",
                     f"{ls.cond:.0f}", f"{ls.residual:.4f}", f"{est.residual:.4f}"])
    return rows


def wrench_table(N, repeat):
    import pinocchio as pin

    rows = []
    for label, (model, pm) in robots().items():
        q, qd, qdd = states(model, N)
        f_ext = np.random.default_rng(3).normal(size=(N, model.n, 6))
        d = pm.createData()
        pq = [pinocchio_configuration(pm, x) for x in q]
        fext = []
        for k in range(N):                                        # Pinocchio's forces: local joint frames
            pin.forwardKinematics(pm, d, pq[k])
            fk = pin.StdVec_Force()
            fk.append(pin.Force.Zero())
            for i in range(model.n):
                R, o = d.oMi[i + 1].rotation, d.oMi[i + 1].translation
                p = rne.fkine(model, q[k], link=i + 1)[:3, 3] if k < 20 else o    # moment point (check the first 20)
                fk.append(pin.Force(R.T @ f_ext[k, i, :3], R.T @ (f_ext[k, i, 3:] + np.cross(p - o, f_ext[k, i, :3]))))
            fext.append(fk)
        pure, fast = paths(model, ["rnea", "rnea_f_ext"])
        with backend("numpy"):
            ours = rne.rnea(pure, q[:20], qd[:20], qdd[:20], f_ext=f_ext[:20]) - rne.friction_torques(model, qd[:20])
        ref = np.array([pin.rnea(pm, d, pq[k], qd[k], qdd[k], fext[k]) for k in range(20)])
        err = np.max(np.abs(ours - ref)) / np.max(np.abs(ref))
        if fast is not None:
            ours = rne.rnea(fast, q[:20], qd[:20], qdd[:20], f_ext=f_ext[:20]) - rne.friction_torques(model, qd[:20])
            err = max(err, np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))
        t = interleaved([Pure(lambda: rne.rnea(pure, q, qd, qdd, f_ext=f_ext)),
                         Pure(lambda: rne.rnea(pure, q, qd, qdd)),
                         lambda: [pin.rnea(pm, d, a, b, c, f) for a, b, c, f in zip(pq, qd, qdd, fext)],
                         *optional(fast, lambda: rne.rnea(fast, q, qd, qdd, f_ext=f_ext))], repeat)
        t_w, t_plain, t_pin, t_fast = t[0], t[1], t[2], (t[3] if fast is not None else None)
        rows.append([label, us(t_w / N), us(t_plain / N), us(t_fast / N) if t_fast else "-", us(t_pin / N),
                     ratio(t_pin, t_w), ratio(t_pin, t_fast), f"{err:.1e}"])
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", "--quick", dest="quick", action="store_true",
                        help="tiny sizes: a smoke test, numbers meaningless (checks the figures are finite)")
    parser.add_argument("--out", default=str(RESULTS), help="results folder (default benchmarks/results)")
    args = parser.parse_args(argv)
    quick = args.quick
    N, repeat = (200, 2) if quick else (10_000, 7)
    out = ["# Regressor, parameter sweeps, identification, external wrenches: rne vs Pinocchio", "",
           *(f"- {line}" for line in machine()),
           f"- N = {N} random states per call, float64; Pinocchio: a Python loop over the states; "
           "best of interleaved rounds", ""]
    out += ["## The joint torque regressor", "",
            "rne: `rne.regressor(model, q, qd, qdd)` on all N states (p = 14 n columns: inertial, armature, "
            "friction); Pinocchio: `computeJointTorqueRegressor` (10 n columns) per state. `ops`: arithmetic "
            "operations of rne's generated kernel. `error`: max |Y_pin pi_pin - Y pi| over the inertial columns "
            "[N m].", "",
            table(["robot", "n", "p", "ops", "rne pure [us/state]", "rne compiled [us/state]",
                   "pinocchio loop [us/state]", "speed-up pure", "speed-up compiled", "rne pure one state [us]",
                   "rne compiled one state [us]", "pinocchio one call [us]", "error"], regressor_table(N, repeat)), ""]
    T, S = (50, 20) if quick else (1000, 200)
    out += ["## A parameter sweep", "",
            "Torques along T states for S parameter sets (+-10 % around the Puma's): one regressor "
            "evaluation and `Y @ Pi.T`, against `rnea` on S models built with `with_parameters`.", "",
            table(["robot", "T", "S", "regressor [ms]", "S x rnea [ms]", "speed-up", "rel. difference"],
                  sweep_table(T, S, repeat)), ""]
    T = 200 if quick else 1001
    out += ["## Identification", "",
            "A 10 s Fourier excitation (5 harmonics of 0.1 Hz) of the Puma 560, torques with 0.05 N m noise; "
            "`base_parameters` (random states, QR) and `identify` (regressor, QR least squares, covariance).", "",
            table(["robot", "samples", "base parameters", "base_parameters [ms]", "identify [ms]", "cond",
                   "max |error| / std"], identify_table(T, repeat)), ""]
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arms = [("Puma 560", rne.models.puma560()),
                ("Panda", rne.models.load("panda").reduced(lock=["panda_finger_joint1", "panda_finger_joint2"]))]
        if not quick:
            arms.append(("TALOS (talos_full)", rne.models.load("talos_full")))
    T = 100 if quick else 1000
    out += ["### One BLAS thread, and the physically consistent fit", "",
            f"{T} random states within the joint limits, torques with noise of 2 % of each joint's RMS torque. "
            "`base_parameters` (QR of the regressor over its random states, not the cached default) and "
            "`identify` (regressor, pivoted QR, covariance) with the BLAS threads as configured and with one "
            "(`rne.identification.BLAS_THREADS = 1`, the default: threadpoolctl limits OpenBLAS during the "
            "decompositions); `physical=True` (one thread): the whole call, and the semidefinite program alone "
            "(cvxpy's compilation and Clarabel's solve). Residuals: relative, least squares and constrained."
            + ("" if not quick else " (--check: TALOS, 44 joints, is left to the full run.)"), "",
            *(f"- {line}" for line in blas_lines()), "",
            table(["robot", "n", "samples", "base parameters", "base_parameters configured [ms]",
                   "base_parameters 1 thread [ms]", "speed-up", "identify configured [ms]", "identify 1 thread [ms]",
                   "speed-up", "physical=True [ms]", "of which the SDP [ms]", "cond", "residual LS",
                   "residual physical"], threads_table(arms, T, 1 if quick else 3)), ""]
    out += ["## External wrenches", "",
            "`rnea(..., f_ext=)` with a wrench on every body (base axes) against `pin.rnea(..., fext)` with the "
            "same forces in Pinocchio's local joint frames (converted beforehand, not timed).", "",
            table(["robot", "rne pure with f_ext [us/state]", "rne pure without [us/state]",
                   "rne compiled with f_ext [us/state]", "pinocchio loop [us/state]", "speed-up pure",
                   "speed-up compiled", "rel. error"], wrench_table(N, repeat)), ""]
    text = "\n".join(out)
    print(text)
    path = write("identification.md", text, args.out)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
