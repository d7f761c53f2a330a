"""The ``rne`` command line (also ``python -m rne``).

Exit status: 0 on success; non-zero on an error, with a message (2 for a usage
error or an unknown exercise, 1 for an answer that needs a missing optional
dependency); `PIPE_CLOSED` (141, as for a program ended by SIGPIPE) when the
reader of the output closes the pipe early, as in
``rne exercise --list | head -1`` -- quietly, without a traceback.  Every file
written is reported with its absolute path.
"""

from __future__ import annotations

import argparse
import difflib
import os
import sys
import warnings
from typing import TYPE_CHECKING, Sequence, TextIO

import numpy as np

from . import exercises, models
from ._version import __version__
from .exercises import CRAIG3_TESTS, programming_exercise, verdicts
from .models.robots import ROBOTS, robot_name
from .simulation import ADAPTIVE, EVENT_DRIVEN, METHODS, method_name, simulate

if TYPE_CHECKING:
    from .simulation.trajectory import Trajectory

__all__ = ["main", "demo", "exercise", "PIPE_CLOSED"]

#: Exit status when stdout is closed before all output is written (128 + SIGPIPE).
PIPE_CLOSED = 141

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


def demo(plot: str | None = "craig3_demo.png", out: TextIO | None = None, scale: float = 1.0) -> dict[str, Trajectory]:
    """Craig's Programming Exercise 6, tests (a), (b), (c), as the exercise asks.

    Prints the state every 0.1 s (Euler, 1 ms steps), a verdict per test, and
    writes a plot to ``plot`` (None or '' for none), printing its path.

    Parameters
    ----------
    plot : str or None
        PNG file to write (relative to the current folder), or None / '' for none.
    out : file, optional
        Where to print (default `sys.stdout`).
    scale : float
        Fraction of the exercise's duration to run (1: all of it).

    Returns
    -------
    dict of str to Trajectory
        The runs of tests (a), (b), (c).
    """
    out = sys.stdout if out is None else out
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


def _scene(name):
    """``rne simulate SCENE``: a built-in scene or an example-robot-data robot, by name in any case."""
    folded = {key.lower(): key for key in SCENES}
    key = name if name in SCENES else folded.get(name.lower())
    if key is not None:
        return SCENES[key]()
    try:
        robot = robot_name(name)
    except ValueError:
        names = {n.lower(): n for n in list(SCENES) + sorted(ROBOTS)}
        close = [names[c] for c in difflib.get_close_matches(name.lower(), list(names), n=3)]
        hint = f"did you mean {' or '.join(map(repr, close))}? " if close else ""
        raise SystemExit(f"rne simulate: unknown scene {name!r}; {hint}scenes: {', '.join(SCENES)}, "
                         "or a robot of rne.models.available()") from None
    try:
        return models.load(robot)
    except (ValueError, ModuleNotFoundError) as exc:
        raise SystemExit(f"rne simulate: {exc}") from None


def _method(text):
    """``--method``: an integrator name in any case (``RK4``, ``rk45``)."""
    try:
        return method_name(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _initial_state(args, model):
    """``--q0``/``--q0-deg``/``--q0-rad`` and ``--qd0``/``--qd0-rad``/``--qd0-deg`` -> SI ``(q0, qd0)``."""
    n, prismatic = model.n, model.prismatic
    if args.q0_rad is not None:
        q0 = _floats(args.q0_rad, "--q0-rad", n)
    else:
        q0 = _floats(args.q0, "--q0/--q0-deg", n)
        q0 = np.where(prismatic, q0, np.radians(q0))
    if args.qd0_deg is not None:
        qd0 = _floats(args.qd0_deg, "--qd0-deg", n)
        qd0 = np.where(prismatic, qd0, np.radians(qd0))
    else:
        qd0 = _floats(args.qd0, "--qd0/--qd0-rad", n)
    return q0, qd0


def _default_method(model):
    """rk4, or ``stick_slip`` where the model has Coulomb friction (which rk4 lets creep)."""
    return "stick_slip" if model.constants.has_coulomb else "rk4"


def _report(caught, err):
    """The warnings of a run, one line each, without the source line Python's warnings show."""
    seen = set()
    for w in caught:
        line = f"rne simulate: {w.category.__name__}: {w.message}"
        if line not in seen:
            seen.add(line)
            print(line, file=err)


def _units(model, quantity):
    revolute, prismatic = {"q": ("rad", "m"), "qd": ("rad/s", "m/s"), "qdd": ("rad/s^2", "m/s^2"),
                           "tau": ("N m", "N")}[quantity]
    return [prismatic if p else revolute for p in model.prismatic]


def simulate_scene(args, out=None, err=None):
    """``rne simulate``: run a scene, write a CSV trajectory and a plot, print the final state.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``rne simulate`` options.
    out, err : file, optional
        Where to print the report and the warnings (default `sys.stdout`, `sys.stderr`).

    Returns
    -------
    Trajectory
    """
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return _simulate_scene(args, out)
        finally:
            _report(caught, err)


def _simulate_scene(args, out):
    model = _scene(args.scene)
    if args.lock:
        model = model.reduced(lock=_locks(args.lock, model))
    gravity = _gravity(args.gravity)
    if gravity is not None:
        model = model.replace(gravity=gravity)
    _writable(args.csv, "--csv")
    if args.plot:
        _writable(args.plot, "--plot")
    n = model.n
    q0, qd0 = _initial_state(args, model)
    tau = _floats(args.tau, "--tau", n)
    method = args.method or _default_method(model)
    traj = simulate(model, q0, qd0, args.duration, torque=tau, dt=args.dt, method=method, every=args.every)
    header = ["t [s]"] + [f"{k}_{j} [{u}]" for k in ("q", "qd", "qdd", "tau")
                          for j, u in zip(model.joint_names, _units(model, k))]
    table = np.column_stack([traj.t, traj.q, traj.qd, traj.qdd, traj.tau])
    np.savetxt(args.csv, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    steps = round(args.duration / traj.dt)
    if method in ADAPTIVE + EVENT_DRIVEN:
        kind = "event-driven" if method in EVENT_DRIVEN else "adaptive"
        if not args.method and method == "stick_slip":
            kind += "; the default for Coulomb friction"
        how = f"{method} ({kind}), output every {traj.dt:g} s"
    elif traj.dt == args.dt:
        how = f"{method}, dt = {traj.dt:g} s ({steps} steps)"
    else:
        how = (f"{method}, dt = {traj.dt:.6g} s ({args.duration:g} s in {steps} equal steps; "
               f"--dt {args.dt:g} is the largest step)")
    g = ", ".join(f"{x:g}" for x in model.gravity)
    print(f"{model.name}: {n} joints ({', '.join(model.joint_names)}), gravity ({g}) m/s^2; "
          f"{args.duration:g} s with {how}", file=out)
    qf = np.where(model.prismatic, traj.q[-1], np.degrees(traj.q[-1]))
    qu = "deg" if not model.prismatic.any() else "m" if model.prismatic.all() else "deg or m"
    qdu = "rad/s" if not model.prismatic.any() else "m/s" if model.prismatic.all() else "rad/s or m/s"
    print(f"final state at t = {traj.t[-1]:g} s: q = ({', '.join(f'{v:.2f}' for v in qf)}) {qu}, "
          f"qd = ({', '.join(f'{v:.4f}' for v in traj.qd[-1])}) {qdu}", file=out)
    print(f"{len(traj.t)} samples written to {os.path.abspath(args.csv)} (t [s], q [rad or m], qd [rad/s or m/s], "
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


def exercise(args: argparse.Namespace, parser: argparse.ArgumentParser, out: TextIO | None = None) -> None:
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


def _parser():
    parser = argparse.ArgumentParser(
        prog="rne", description="Robot manipulator dynamics by recursive Newton-Euler.",
        epilog="Every file written is reported with its path; relative paths are in the current folder. "
               f"Exit status: 0 on success, non-zero on an error (the message says why), {PIPE_CLOSED} when the "
               "reader of the output closes the pipe early (rne exercise --list | head -1), quietly.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="Craig's Programming Exercise 6 on the three-link arm: tests (a), (b), (c)")
    p.add_argument("--plot", default="craig3_demo.png",
                   help="PNG file to write (default craig3_demo.png in the current folder; '' for none)")
    p = sub.add_parser("exercise", help="print the answer of one of Craig's chapter 6 exercises")
    p.add_argument("name", nargs="?", metavar="ID",
                   help="an exercise id, in any case: " + ", ".join(exercises.EXERCISES))
    p.add_argument("--list", action="store_true", help="list the exercises, their titles and notebooks")
    p = sub.add_parser("simulate", help="simulate a scene and write its trajectory (CSV) and a plot",
                       description="Simulate a scene and write its trajectory (CSV) and a plot; every file "
                                   "written is reported with its path. Write a negative first value with '=': "
                                   "--q0=-60,90,30.")
    p.add_argument("scene", help=f"one of {', '.join(SCENES)} or a robot of rne.models.available(), in any case")
    p.add_argument("--duration", type=float, default=1.0, help="simulated time [s] (default 1)")
    p.add_argument("--dt", type=float, default=1e-3,
                   help="largest integration step [s] (default 0.001): the run takes ceil(duration / dt) equal "
                        "steps; for the adaptive and event-driven methods the output interval [s]")
    names = sorted(METHODS) + list(ADAPTIVE) + list(EVENT_DRIVEN)
    p.add_argument("--method", default=None, type=_method, choices=names, metavar="METHOD",
                   help=f"integrator, in any case: {', '.join(names)} (default rk4; stick_slip for a model with "
                        "Coulomb friction, e.g. puma560, which rk4 would let creep)")
    p.add_argument("--every", type=float, default=None, help="recording interval [s] (default every step)")
    p.add_argument("--gravity", default=None, metavar="GX,GY,GZ",
                   help="gravity in the base frame [m/s^2], or 0 for none (default: the scene's; "
                        "MATLAB 6C has none: --gravity 0)")
    p.add_argument("--lock", default="", metavar="JOINT[=VALUE],...",
                   help="joints to lock, by name or 0-based index, at VALUE [deg, or m for prismatic; default 0], "
                        "e.g. --lock panda_finger_joint1,panda_finger_joint2; the other options then refer to "
                        "the joints left")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--q0", "--q0-deg", dest="q0", default="", metavar="Q0",
                   help="initial joint positions, comma-separated, in DEGREES (m for prismatic; default 0)")
    g.add_argument("--q0-rad", dest="q0_rad", default=None, metavar="Q0",
                   help="initial joint positions, comma-separated, in radians (m for prismatic)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--qd0", "--qd0-rad", dest="qd0", default="", metavar="QD0",
                   help="initial joint velocities, comma-separated, in rad/s (m/s for prismatic; default 0)")
    g.add_argument("--qd0-deg", dest="qd0_deg", default=None, metavar="QD0",
                   help="initial joint velocities, comma-separated, in deg/s (m/s for prismatic)")
    p.add_argument("--tau", default="", help="constant joint torques, comma-separated [N m, or N for prismatic; "
                                             "default 0]")
    p.add_argument("--csv", default="trajectory.csv",
                   help="CSV file to write (default trajectory.csv in the current folder), SI units: angles in "
                        "rad, rates in rad/s; the header names each column's unit")
    p.add_argument("--plot", default="trajectory.png",
                   help="PNG file to write (default trajectory.png in the current folder; '' for none)")
    return parser


def _run(argv):
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "demo":
        demo(args.plot)
    elif args.command == "exercise":
        exercise(args, parser)
    elif args.command == "simulate":
        try:
            simulate_scene(args)
        except BrokenPipeError:
            raise
        except (ValueError, TypeError) as exc:
            parser.exit(2, f"rne simulate: {exc}\n")
        except OSError as exc:
            parser.exit(2, f"rne simulate: cannot write the output: {exc}\n")
    return 0


def _silence_stdout():
    """Point stdout at devnull, so that the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (AttributeError, OSError, ValueError):    # no file descriptor (an in-memory stdout)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """The ``rne`` command: ``rne demo``, ``rne exercise``, ``rne simulate``, ``rne --version``.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0, or `PIPE_CLOSED` when stdout was closed early (the
        output is then dropped quietly).  Usage errors raise SystemExit (2).
    """
    try:
        try:
            return _run(argv)
        finally:
            sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()
        return PIPE_CLOSED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
