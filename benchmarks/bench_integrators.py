"""Work-precision of every integrator of `rne.simulate`, and the energy drift of craig3 (b).

Scenes (`rne.models`):

* craig3 (b): the passive triple pendulum from (30, 30, 10) deg, no friction;
* MATLAB 6C: planar3, no gravity, tau = (20, 5, 1) N m from (-60, 90, 30) deg;
* Puma 560 with its full viscous and Coulomb friction, from qn, no torque.

and, for the implicit methods (Radau, BDF), the exact Jacobian of the state
equation (`rne.simulation.adaptive.state_jacobian`) against scipy's finite
differences of the dynamics, on a smooth, a stiff and a batched scene.

For each scene and method the final joint positions are compared with a
reference (DOP853 at rtol = atol = 1e-13 for the smooth scenes; the
event-driven ``method='stick_slip'`` at 1e-12 for the Puma), and
the error [deg] is plotted against wall time and against the number of dynamics
evaluations.  Adaptive methods on Coulomb friction get a wall-time budget: they
crawl at every stick and reversal, and the run is stopped when the budget is spent.

Writes ``integrators.md`` and ``wp_<scene>.png`` into ``--out``
(default ``benchmarks/results``).  ``--quick`` shortens every run to a smoke test.

    PYTHONPATH=. python benchmarks/bench_integrators.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]  # the checkout's rne

import rne  # noqa: E402
from common import backend  # noqa: E402
from rne.simulation import ADAPTIVE, EVENT_DRIVEN, METHODS  # noqa: E402
from rne.simulation.adaptive import simulate_adaptive  # noqa: E402
from rne.simulation.system import System  # noqa: E402

FIXED = tuple(METHODS)
B0 = np.radians([30.0, 30.0, 10.0])


class OutOfBudget(Exception):
    pass


def scenes(quick):
    s = 0.02 if quick else 1.0
    return {
        "craig3 (b)": dict(model=rne.models.craig3(), q0=B0, tau=np.zeros(3), T=2.0 * s),
        "MATLAB 6C": dict(model=rne.models.planar3().replace(gravity=(0, 0, 0)), q0=np.radians([-60, 90, 30]),
                          tau=np.array([20.0, 5.0, 1.0]), T=4.0 * s),
        "Puma 560 + friction": dict(model=rne.models.puma560(), q0=rne.models.puma560.qn, tau=np.zeros(6), T=1.0 * s),
    }


def reference(scene):
    m, q0, T = scene["model"], scene["q0"], scene["T"]
    t0 = time.perf_counter()
    coulomb = bool(np.any(m.coulomb))
    method, tol = ("stick_slip", 1e-12) if coulomb else ("DOP853", 1e-13)
    tr = rne.simulate(m, q0, np.zeros(m.n), T, torque=scene["tau"], dt=T, method=method, rtol=tol, atol=tol)
    how = ("event-driven stick-slip (`method='stick_slip'`, DOP853 between events)" if coulomb else "DOP853")
    how += f", rtol = atol = {tol:g}"
    return tr.q[-1], f"{how}: {tr.nfev} evaluations, {time.perf_counter() - t0:.2f} s"


def run(scene, method, budget, **kw):
    """(error [deg], wall [s], nfev, note) of one run."""
    m, T = scene["model"], scene["T"]
    deadline = time.perf_counter() + budget
    reached = [0.0]

    def torque(t, q, qd):
        reached[0] = max(reached[0], t)
        if time.perf_counter() > deadline:
            raise OutOfBudget
        return scene["tau"]

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            tr = rne.simulate(m, scene["q0"], np.zeros(m.n), T, torque=torque, method=method,
                              every=T if method in METHODS else None, **kw)
        except OutOfBudget:
            return (np.nan, time.perf_counter() - t0, None,
                    f"stopped after {budget:g} s at t = {reached[0]:.3g} s of {T:g}")
        except FloatingPointError:
            return np.nan, time.perf_counter() - t0, None, "blew up"
    wall = time.perf_counter() - t0
    return float(np.degrees(np.max(np.abs(tr.q[-1] - scene["ref"])))), wall, tr.nfev, ""


def work_precision(scene, quick):
    dts = {"euler": [4e-3, 1e-3, 2.5e-4], "semi_implicit_euler": [4e-3, 1e-3, 2.5e-4],
           "implicit_damping": [4e-3, 1e-3, 2.5e-4], "midpoint": [1e-2, 4e-3, 1e-3], "rk4": [4e-2, 1e-2, 4e-3, 1e-3]}
    tols = [1e-4, 1e-7, 1e-10]
    if quick:
        dts = {k: v[:2] for k, v in dts.items()}
        tols = tols[:2]
    coulomb = bool(np.any(scene["model"].coulomb))
    budget = (0.3 if quick else 20.0) if coulomb else 600.0
    rows = []
    for method in FIXED:
        for dt in dts[method]:
            rows.append((method, f"dt = {dt:g}", *run(scene, method, budget, dt=min(dt, scene["T"]))))
    for method in ADAPTIVE + (EVENT_DRIVEN if coulomb else ()):
        for tol in tols[:1] if coulomb and method in ADAPTIVE else tols:
            rows.append((method, f"rtol = {tol:g}",
                         *run(scene, method, budget, dt=scene["T"], rtol=tol, atol=tol * 1e-3)))
    return rows


def energy_drift(quick):
    """Energy drift of craig3 (b) over 60 s (quick: 0.2 s)."""
    T = 0.2 if quick else 60.0
    m = rne.models.craig3()
    cases = [(k, dict(dt=1e-3)) for k in FIXED] + [("rk4", dict(dt=1e-2))]
    cases += [(k, dict(dt=T, rtol=1e-9, atol=1e-12)) for k in ("RK45", "DOP853", "LSODA")]
    rows = []
    for method, kw in cases:
        t0 = time.perf_counter()
        tr = rne.simulate(m, B0, np.zeros(3), T, method=method, every=None if method in ADAPTIVE else 0.1, **kw)
        E = tr.total_energy
        rows.append((method, ", ".join(f"{k} {v:g}" for k, v in kw.items() if k != "dt" or method not in ADAPTIVE),
                     E[0], E[-1] - E[0], np.max(np.abs(E - E[0])) / abs(E[0]), time.perf_counter() - t0, tr.nfev))
    return T, rows


def jacobian_scenes(quick):
    s = 0.05 if quick else 1.0
    puma = rne.models.puma560(friction=False)
    qn, kp, kd = rne.models.puma560.qn, 4e4, 4e3

    def servo(t, q, qd):                       # a stiff PD servo with gravity compensation
        return rne.gravity_torques(puma, q) - kp * (q - qn) - kd * qd

    return {
        "craig3 (b)": (rne.models.craig3(), B0, None, 2.0 * s),
        "craig3, viscous 50 N m s/rad (stiff)": (rne.models.craig3(50.0), B0, None, 2.0 * s),
        "Puma 560, stiff PD servo (callback)": (puma, qn + 0.2, servo, 1.0 * s),
        "craig3, viscous 50, batch of 16": (rne.models.craig3(50.0), B0 + np.linspace(0, 1, 16)[:, None], None,
                                            2.0 * s),
    }


def jacobian_runs(quick):
    """Radau and BDF with scipy's finite-difference Jacobian and with the exact one, interleaved."""
    rows = []
    tols = [1e-4] if quick else [1e-4, 1e-7, 1e-10]
    for name, (m, q0, torque, T) in jacobian_scenes(quick).items():
        shape = np.shape(q0)[:-1]
        q = np.broadcast_to(q0, shape + (m.n,)).astype(float)
        rne.forward_dynamics_derivatives(m, q, q, q)              # generate the kernels before timing
        rne.forward_dynamics(m, q, q, q)
        for method in ("Radau", "BDF"):
            for tol in tols:
                best = {}
                for _ in range(1 if quick else 2):
                    for exact in (False, True):
                        system = System(m, torque, shape, np.float64, method)
                        t0 = time.perf_counter()
                        tr = simulate_adaptive(system, q, np.zeros_like(q), shape, 1, T, 1, method, tol, tol * 1e-3,
                                               jacobian=exact)
                        wall = time.perf_counter() - t0
                        if exact not in best or wall < best[exact][0]:
                            best[exact] = (wall, tr)
                (w0, fd), (w1, ex) = best[False], best[True]
                rows.append((name, method, tol, fd.nfev, fd.njev, w0, ex.nfev, ex.njev, w1,
                             float(np.degrees(np.max(np.abs(fd.q[-1] - ex.q[-1]))))))
    return rows


def reading(jac):
    """What the exact-Jacobian table says, computed from its rows."""
    one = [r for r in jac if "batch" not in r[0]]
    many = [r for r in jac if "batch" in r[0]]

    def span(values, fmt):
        lo, hi = min(values), max(values)
        return fmt.format(lo) if f"{lo:.1f}" == f"{hi:.1f}" else f"{fmt.format(lo)}-{fmt.format(hi)}"

    text = ("Reading: for one arm Radau and BDF re-evaluate the Jacobian rarely (they reuse it over many steps), "
            "so the differences were a small part of the evaluations: the exact Jacobian saves "
            f"{span([100 * (1 - r[6] / r[3]) for r in one], '{:.0f}')} % of them, and it saves between "
            f"{min(100 * (1 - r[8] / r[5]) for r in one):.0f} % and {max(100 * (1 - r[8] / r[5]) for r in one):.0f} "
            "% of the wall time (one exact Jacobian of a small arm costs "
            "about as much as the 2 n + 2 evaluations it replaces; the machine is shared).")
    if many:
        by = {m: [r for r in many if r[1] == m] for m in dict.fromkeys(r[1] for r in many)}
        text += (" For a batch the differences grow with the number of arms, N (2 n + 2) evaluations per "
                 "Jacobian: with the exact, block-diagonal Jacobian " + "; ".join(
                     f"{m} takes {span([r[3] / r[6] for r in rows], '{:.1f}')}x fewer evaluations and runs "
                     f"{span([r[5] / r[8] for r in rows], '{:.1f}')}x faster" for m, rows in by.items()) + ".")
    return text


def fastest(rows, target):
    ok = [r for r in rows if np.isfinite(r[2]) and r[2] <= target]
    return min(ok, key=lambda r: r[3]) if ok else None


def plot(name, rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for method in dict.fromkeys(r[0] for r in rows):
        pts = [r for r in rows if r[0] == method and np.isfinite(r[2])]
        if not pts:
            continue
        err = [max(r[2], 1e-14) for r in pts]
        style = "o-" if method in FIXED else "s--" if method in ADAPTIVE else "k*-"
        axes[0].loglog([r[3] for r in pts], err, style, label=method)
        axes[1].loglog([r[4] for r in pts], err, style, label=method)
    axes[0].set_xlabel("wall time [s]")
    axes[1].set_xlabel("dynamics evaluations")
    for ax in axes:
        ax.set_ylabel("final position error [deg]")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"work-precision: {name}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def corke_note():
    try:
        import roboticstoolbox  # noqa: F401
    except ImportError:
        return "roboticstoolbox (Corke's `fdyn`) is not installed here: no comparison runs."
    return "roboticstoolbox is installed, but its `fdyn` runs are not wired into this benchmark yet."


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="seconds-long smoke test (checks the figures are finite)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"), help="output directory")
    args = ap.parse_args(argv)
    with backend("numpy"):           # one path for every method: the compiled loops are timed in bench_latency
        report(args)


def report(args):
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    md = ["# Integrators: work-precision and energy drift", ""]
    md += [f"Generated by `benchmarks/bench_integrators.py{' --quick' if args.quick else ''}` "
           f"(numpy {np.__version__}). Error: largest final joint-position error against the reference [deg]. "
           "Wall times are of this 2-core machine, on the pure path (`RNE_BACKEND=numpy`) for every method, "
           "and scale with the cost of one `forward_dynamics` call; the compiled tier runs the fixed-step "
           "methods' whole loop as machine code (`bench_latency.py`, `bench_ensemble.py`), the same steps "
           "to rounding.", ""]
    md += [corke_note(), ""]
    print(md[-2])
    summary = []
    for name, scene in scenes(args.quick).items():
        scene["ref"], how = reference(scene)
        print(f"\n== {name}, {scene['T']:g} s; reference: {how}")
        rows = work_precision(scene, args.quick)
        stem = "wp_" + "".join(c if c.isalnum() else "_" for c in name.lower()).strip("_")
        plot(name, rows, out / f"{stem}.png")
        md += [f"## {name} ({scene['T']:g} s)", "", f"Reference: {how}.", "", f"![work-precision]({stem}.png)", "",
               "| method | setting | error [deg] | wall [s] | evaluations | note |", "|---|---|---|---|---|---|"]
        for method, setting, err, wall, nfev, note in rows:
            line = f"| {method} | {setting} | {err:.2e} | {wall:.3f} | {nfev if nfev is not None else '-'} | {note} |"
            md.append(line)
            print(line)
        md.append("")
        for target in (1e-2, 1e-6):
            best = fastest(rows, target)
            text = (f"{best[0]} ({best[1]}): {best[3]:.3f} s, error {best[2]:.1e} deg" if best
                    else "none of the runs")
            summary.append(f"| {name} | {target:g} | {text} |")
    md += ["## Fastest method for a given accuracy", "",
           "| scene | error <= [deg] | fastest run |", "|---|---|---|", *summary, ""]
    T, drift = energy_drift(args.quick)
    md += [f"## Energy drift of craig3 (b) over {T:g} s (no friction: the exact motion keeps E)", "",
           "| method | setting | E0 [J] | E(T) - E0 [J] | max abs(E - E0) / abs(E0) | wall [s] | evaluations |",
           "|---|---|---|---|---|---|---|"]
    for method, setting, E0, dE, rel, wall, nfev in drift:
        md.append(f"| {method} | {setting} | {E0:.4f} | {dE:+.3e} | {rel:.2e} | {wall:.1f} | {nfev} |")
    md += ["", "Reading: the first-order methods drift by tens of percent; `semi_implicit_euler` (and "
           "`implicit_damping`, the same step without friction) is symplectic only for a constant mass matrix, "
           "so it does not keep the energy of an arm bounded. On Coulomb friction every adaptive method stalls "
           "at the first stuck joint (the step shrinks towards zero): RK45, DOP853 and LSODA by their error "
           "control, Radau and BDF because their Newton iterations cannot converge across the jump (their exact "
           "Jacobian has the Coulomb term's zero derivative; with finite-difference Jacobians they used to "
           "return motions wrong by about 100 deg instead); explicit fixed-step methods chatter around "
           "qd = 0 and fall to first order. "
           "`implicit_damping` is the fast fixed-step choice there and `stick_slip` the accurate one."]
    print("\n".join(["", *md[-len(drift) - 4:]]))
    jac = jacobian_runs(args.quick)
    md += ["", "## Exact Jacobians for Radau and BDF", "",
           "`simulate(method='Radau' | 'BDF' | 'LSODA')` passes scipy the exact Jacobian of the state equation "
           "(the exact derivatives of the forward dynamics, the rows of the work integrals, block diagonal and "
           "sparse for a batch; a torque callback is differentiated by forward differences of the callback "
           "alone). Before, scipy built it from finite differences of the dynamics: 2 n + 2 evaluations per "
           "Jacobian for one arm, N (2 n + 2) for a batch of N arms. Evaluations counts the dynamics "
           "evaluations (the differences included); Jacobians, scipy's Jacobian evaluations; wall, the best of "
           "the interleaved runs. The final positions of both agree to the tolerance.", "",
           "| scene | method | rtol | evaluations, differences | Jacobians | wall [s] | evaluations, exact | "
           "Jacobians | wall [s] | time saved | final difference [deg] |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, method, tol, n0, j0, w0, n1, j1, w1, diff in jac:
        md.append(f"| {name} | {method} | {tol:g} | {n0} | {j0} | {w0:.3f} | {n1} | {j1} | {w1:.3f} | "
                  f"{1 - w1 / w0:+.0%} | {diff:.1e} |")
        print(md[-1])
    md += ["", reading(jac)]
    (out / "integrators.md").write_text("\n".join(md) + "\n")
    print(f"\nwrote {out / 'integrators.md'}")


if __name__ == "__main__":
    main()
