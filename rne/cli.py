"""The ``rne`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from . import models
from .integrate import simulate

__all__ = ["main", "demo"]

HANGING = np.radians([-90.0, 0.0, 0.0])

#: The Programming Exercise's three tests:
#: (name, theta0 [deg], viscous [N m s/rad], simulated time [s]).
#: Test (c) runs until the damped swing has died out (its slowest mode decays
#: with a time constant of about 2.5 s).
CRAIG3_TESTS = (
    ("a", (-90.0, 0.0, 0.0), 0.0, 5.0),
    ("b", (30.0, 30.0, 10.0), 0.0, 5.0),
    ("c", (30.0, 30.0, 10.0), 5.0, 20.0),
)


def run_craig3_tests(dt=1e-3, every=0.1, method="euler", scale=1.0):
    """Simulate tests (a), (b), (c) of Craig's Programming Exercise 6 on craig3.

    Parameters
    ----------
    dt : float
        Integration step [s] (the exercise: 1 ms).
    every : float
        Printing / recording interval [s] (the exercise: 0.1 s).
    method : str
        Fixed-step method of `rne.update` (the exercise: Euler).
    scale : float
        Factor on each test's simulated time.

    Returns
    -------
    dict
        Test name -> `Trajectory` sampled every ``every`` seconds.
    """
    out = {}
    for name, theta0, viscous, duration in CRAIG3_TESTS:
        model = models.craig3(viscous=viscous)
        out[name] = simulate(model, np.radians(theta0), np.zeros(3), duration * scale, dt=dt, method=method, every=every)
    return out


def verdicts(runs):
    """One line per test: at rest / energy drift / decay to rest."""
    a, b, c = runs["a"], runs["b"], runs["c"]
    moved = np.max(np.abs(a.q - a.q[0]))
    lines = [f"(a) {'at rest' if moved < 1e-9 else 'MOVED'}: largest joint excursion {moved:.1e} rad"]
    E = b.total_energy
    drift = E[-1] - E[0]
    lines.append(
        f"(b) energy drift of the {b.method} integrator: {drift:+.4f} J over {b.t[-1]:g} s "
        f"({drift / abs(E[0]) * 100:+.2f}% of E0 = {E[0]:.3f} J; no friction, so the exact motion keeps E constant)"
    )
    err = np.degrees(np.max(np.abs(c.q[-1, :2] - HANGING[:2])))
    speed = np.max(np.abs(c.qd[-1]))
    ok = err < 0.1 and speed < 1e-3
    lines.append(
        f"(c) {'decays to the hanging rest' if ok else 'NOT at rest yet'}: after {c.t[-1]:g} s, "
        f"|(theta1, theta2) - (-90, 0)| = {err:.1e} deg, |thetadot| = {speed:.1e} rad/s "
        f"(theta3 = {np.degrees(c.q[-1, 2]):.2f} deg: link 3's centre of mass is on its axis, so any theta3 is at rest)"
    )
    return lines


def plot_craig3(runs, path):
    """Joint angles of the three tests and the energy of (b) and (c), to ``path``."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return "matplotlib is not installed: no plot written (pip install 'rne[plot]')"
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for ax, name in zip(axes.flat, "abc"):
        run = runs[name]
        for j in range(3):
            ax.plot(run.t, np.degrees(run.q[:, j]), label=f"theta{j + 1}")
        ax.set(title=f"test ({name})", xlabel="time [s]", ylabel="joint angle [deg]")
        ax.legend()
    ax = axes[1, 1]
    for name in "bc":
        ax.plot(runs[name].t, runs[name].total_energy, label=f"test ({name})")
    ax.set(title="total energy", xlabel="time [s]", ylabel="energy [J]")
    ax.legend()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return f"plot written to {path}"


def demo(plot="craig3_demo.png", out=sys.stdout, scale=1.0):
    """Craig's Programming Exercise 6, tests (a), (b), (c), as the exercise asks.

    Prints the state every 0.1 s (Euler, 1 ms steps), a verdict per test, and
    writes a plot to ``plot`` (None or '' for none).
    """
    runs = run_craig3_tests(scale=scale)
    for (name, theta0, viscous, _), run in zip(CRAIG3_TESTS, runs.values()):
        print(f"\ncraig3 test ({name}): theta0 = {theta0} deg, thetadot0 = 0, tau = 0, "
              f"viscous = {viscous} N m s/rad; Euler, dt = 1 ms", file=out)
        print(f"{'t [s]':>6} {'theta1':>9} {'theta2':>9} {'theta3':>9}   "
              f"{'thetadot1':>10} {'thetadot2':>10} {'thetadot3':>10}", file=out)
        for t, q, qd in zip(run.t, run.q, run.qd):
            print(f"{t:6.2f} " + " ".join(f"{v:9.3f}" for v in np.degrees(q)) + "   "
                  + " ".join(f"{v:10.4f}" for v in qd), file=out)
    print("\nangles in deg, rates in rad/s", file=out)
    for line in verdicts(runs):
        print(line, file=out)
    if plot:
        print(plot_craig3(runs, plot), file=out)
    return runs


def main(argv=None):
    parser = argparse.ArgumentParser(prog="rne", description="Robot manipulator dynamics by recursive Newton-Euler.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="Craig's Programming Exercise 6 on the three-link arm: tests (a), (b), (c)")
    p.add_argument("--plot", default="craig3_demo.png", help="PNG file to write ('' for none)")
    args = parser.parse_args(argv)
    if args.command == "demo":
        demo(args.plot)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
