"""The ``rne`` command line."""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from . import exercises, models
from .exercises import CRAIG3_TESTS, programming_exercise, verdicts
from .simulation import ADAPTIVE, EVENT_DRIVEN, METHODS, simulate

__all__ = ["main", "demo", "exercise"]

#: Scenes `rne simulate` knows besides the robots of ``rne.models.available()``.
SCENES = {"craig3": models.craig3, "planar2_steel": models.planar2_steel, "planar3": models.planar3,
          "two_link": models.two_link, "puma560": models.puma560}

def plot_craig3(runs, path):
    """Joint angles of the three tests and the energy of (b) and (c), to ``path``."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from . import plot
    except ImportError:
        return "matplotlib is not installed: no plot written (pip install 'rne[plot]')"
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    for ax, name in zip(axes.flat, "abc"):
        plot.joints(runs[name], "q", ax).set_title(f"test ({name})")
    ax = axes[1, 1]
    for name in "bc":
        ax.plot(runs[name].t, runs[name].total_energy, label=f"test ({name})")
    ax.set(title="total energy", xlabel="time [s]", ylabel="energy [J]")
    ax.legend()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return f"plot written to {os.path.abspath(path)}"


def demo(plot="craig3_demo.png", out=sys.stdout, scale=1.0):
    """Craig's Programming Exercise 6, tests (a), (b), (c), as the exercise asks.

    Prints the state every 0.1 s (Euler, 1 ms steps), a verdict per test, and
    writes a plot to ``plot`` (None or '' for none).
    """
    runs = programming_exercise(scale=scale)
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


def _floats(text, name, n):
    try:
        values = np.array([float(v) for v in text.split(",")]) if text else np.zeros(n)
    except ValueError:
        raise SystemExit(f"rne simulate: {name} must be {n} comma-separated numbers, got {text!r}") from None
    if values.shape != (n,):
        raise SystemExit(f"rne simulate: {name} must have {n} values for this scene, got {values.size}")
    return values


def _gravity(text):
    """``--gravity``: three numbers [m/s^2], or a single 0 for none; None keeps the scene's."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if values == [0.0]:
        return (0.0, 0.0, 0.0)
    if len(values) != 3:
        raise SystemExit(f"rne simulate: --gravity must be gx,gy,gz [m/s^2] (base frame) or 0 for none, got {text!r}")
    return tuple(values)


def _locks(text, model):
    """``--lock``: ``joint[=value],...`` -> ``{index: value [rad or m]}`` (values in deg, or m for prismatic)."""
    out = {}
    for item in filter(None, (x.strip() for x in text.split(","))):
        key, _, value = item.partition("=")
        key = key.strip()
        try:
            j = model.joint_index(int(key) if key.lstrip("-").isdigit() else key, "--lock")
        except (TypeError, ValueError) as exc:
            raise SystemExit(f"rne simulate: {exc}") from None
        try:
            v = float(value) if value.strip() else 0.0
        except ValueError:
            raise SystemExit(f"rne simulate: --lock {item!r}: the value must be a number "
                             "[deg, or m for prismatic]") from None
        out[j] = v if model.prismatic[j] else float(np.radians(v))
    return out


def _writable(path, option):
    """Fail before the run, with a clear message, when ``path`` cannot be written."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK) or os.path.isdir(path):
        raise SystemExit(f"rne simulate: cannot write {option} {path}: "
                         + ("it is a directory" if os.path.isdir(path) else f"no writable directory {folder}"))


def _units(model, quantity):
    revolute, prismatic = {"q": ("rad", "m"), "qd": ("rad/s", "m/s"), "qdd": ("rad/s^2", "m/s^2"),
                           "tau": ("N m", "N")}[quantity]
    return [prismatic if p else revolute for p in model.prismatic]


def simulate_scene(args, out=None):
    """``rne simulate``: run a scene, write a CSV trajectory and a plot, print the final state."""
    out = sys.stdout if out is None else out
    if args.scene in SCENES:
        model = SCENES[args.scene]()
    else:
        try:
            model = models.load(args.scene)
        except (ValueError, ModuleNotFoundError) as exc:
            raise SystemExit(f"rne simulate: {exc}") from None
    if args.lock:
        model = model.reduced(lock=_locks(args.lock, model))
    gravity = _gravity(args.gravity)
    if gravity is not None:
        model = model.replace(gravity=gravity)
    _writable(args.csv, "--csv")
    if args.plot:
        _writable(args.plot, "--plot")
    n = model.n
    q0 = _floats(args.q0, "--q0", n)
    q0 = np.where(model.prismatic, q0, np.radians(q0))
    qd0, tau = _floats(args.qd0, "--qd0", n), _floats(args.tau, "--tau", n)
    traj = simulate(model, q0, qd0, args.duration, torque=tau, dt=args.dt, method=args.method, every=args.every)
    header = ["t [s]"] + [f"{k}_{j} [{u}]" for k in ("q", "qd", "qdd", "tau")
                          for j, u in zip(model.joint_names, _units(model, k))]
    table = np.column_stack([traj.t, traj.q, traj.qd, traj.qdd, traj.tau])
    np.savetxt(args.csv, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    steps = round(args.duration / traj.dt)
    if args.method in ADAPTIVE + EVENT_DRIVEN:
        how = f"{args.method} (adaptive), output every {traj.dt:g} s"
    elif traj.dt == args.dt:
        how = f"{args.method}, dt = {traj.dt:g} s ({steps} steps)"
    else:
        how = (f"{args.method}, dt = {traj.dt:.6g} s ({args.duration:g} s in {steps} equal steps; "
               f"--dt {args.dt:g} is the largest step)")
    g = ", ".join(f"{x:g}" for x in model.gravity)
    print(f"{model.name}: {n} joints ({', '.join(model.joint_names)}), gravity ({g}) m/s^2; "
          f"{args.duration:g} s with {how}", file=out)
    qf = np.where(model.prismatic, traj.q[-1], np.degrees(traj.q[-1]))
    qu = "deg" if not model.prismatic.any() else "m" if model.prismatic.all() else "deg or m"
    qdu = "rad/s" if not model.prismatic.any() else "m/s" if model.prismatic.all() else "rad/s or m/s"
    print(f"final state at t = {traj.t[-1]:g} s: q = ({', '.join(f'{v:.2f}' for v in qf)}) {qu}, "
          f"qd = ({', '.join(f'{v:.4f}' for v in traj.qd[-1])}) {qdu}", file=out)
    print(f"{len(traj.t)} samples written to {args.csv} (t [s], q [rad or m], qd [rad/s or m/s], "
          "qdd [rad/s^2 or m/s^2], tau [N m or N]: angles in rad, as the header says)", file=out)
    if args.plot:
        try:
            import matplotlib

            matplotlib.use("Agg")
            from . import plot
        except ImportError:
            print("matplotlib is not installed: no plot written (pip install 'rne[plot]')", file=out)
            return traj
        fig = plot.trajectory(traj, ("q", "qd", "tau"), title=f"{model.name}: {how}")
        fig.savefig(args.plot, dpi=100)
        print(f"plot written to {os.path.abspath(args.plot)}", file=out)
    return traj


def exercise(args, parser, out=None):
    """``rne exercise ID`` / ``rne exercise --list``: print an answer, or the list of exercises."""
    out = sys.stdout if out is None else out
    if args.list:
        print("\n".join(exercises.listing()), file=out)
        return
    if not args.name:
        parser.exit(2, "rne exercise: give an exercise ID (rne exercise --list shows them)\n")
    try:
        lines = exercises.report(args.name)
    except ValueError as exc:
        parser.exit(2, f"rne exercise: {exc}\n")
    except ImportError as exc:
        parser.exit(1, f"rne exercise {args.name}: {exc}\n")
    print("\n".join(lines), file=out)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="rne", description="Robot manipulator dynamics by recursive Newton-Euler.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="Craig's Programming Exercise 6 on the three-link arm: tests (a), (b), (c)")
    p.add_argument("--plot", default="craig3_demo.png", help="PNG file to write ('' for none)")
    p = sub.add_parser("exercise", help="print the answer of one of Craig's chapter 6 exercises")
    p.add_argument("name", nargs="?", metavar="ID",
                   help="an exercise id, in any case: " + ", ".join(exercises.EXERCISES))
    p.add_argument("--list", action="store_true", help="list the exercises, their titles and notebooks")
    p = sub.add_parser("simulate", help="simulate a scene and write its trajectory (CSV) and a plot")
    p.add_argument("scene", help=f"one of {', '.join(SCENES)} or a robot of rne.models.available()")
    p.add_argument("--duration", type=float, default=1.0, help="simulated time [s] (default 1)")
    p.add_argument("--dt", type=float, default=1e-3,
                   help="largest integration step [s] (default 0.001): the run takes ceil(duration / dt) equal steps")
    p.add_argument("--method", default="rk4", choices=sorted(METHODS) + list(ADAPTIVE) + list(EVENT_DRIVEN))
    p.add_argument("--every", type=float, default=None, help="recording interval [s] (default every step)")
    p.add_argument("--gravity", default=None, metavar="GX,GY,GZ",
                   help="gravity in the base frame [m/s^2], or 0 for none (default: the scene's; "
                        "MATLAB 6C has none: --gravity 0)")
    p.add_argument("--lock", default="", metavar="JOINT[=VALUE],...",
                   help="joints to lock, by name or 0-based index, at VALUE [deg, or m for prismatic; default 0], "
                        "e.g. --lock panda_finger_joint1,panda_finger_joint2; the other options then refer to "
                        "the joints left")
    p.add_argument("--q0", default="", help="initial joint positions, comma-separated, in DEGREES (m for prismatic); "
                                            "write --q0=-60,90,30 when the first is negative")
    p.add_argument("--qd0", default="", help="initial joint velocities, comma-separated, in rad/s (m/s for prismatic)")
    p.add_argument("--tau", default="", help="constant joint torques, comma-separated [N m or N]")
    p.add_argument("--csv", default="trajectory.csv",
                   help="CSV file to write (default trajectory.csv), SI units: angles in rad, rates in rad/s; "
                        "the header names each column's unit")
    p.add_argument("--plot", default="trajectory.png", help="PNG file to write ('' for none)")
    args = parser.parse_args(argv)
    if args.command == "demo":
        demo(args.plot)
    elif args.command == "exercise":
        exercise(args, parser)
    elif args.command == "simulate":
        try:
            simulate_scene(args)
        except (ValueError, TypeError) as exc:
            parser.exit(2, f"rne simulate: {exc}\n")
        except OSError as exc:
            parser.exit(2, f"rne simulate: cannot write the output: {exc}\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
