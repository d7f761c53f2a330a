"""Controllers in the loop: computed-torque and operational-space control of the Panda, three ways.

The Panda (7 arm joints, fingers locked) tracks a moving target for
``duration`` seconds of RK4 with 1 ms steps, the controller evaluated at every
stage of every step:

* **computed torque** (joint space): ``q_d(t) = q_home + A sin(w t)``,
  ``tau = rnea(q, qd, qdd_d + Kp e + Kd e')``;
* **operational space** (the hand's TCP position): ``x_d(t)`` a circle of
  5 cm, ``qdd = Jbar (xdd_d + Kp e_x + Kd e_x' - Jdot qd) + (I - Jbar J)
  qdd_0`` with ``Jbar = M^-1 J^T (J M^-1 J^T)^-1`` (the dynamically
  consistent inverse) and a joint-space posture ``qdd_0`` in its null space,
  ``tau = rnea(q, qd, qdd)`` (that is ``M qdd + h``, Khatib's torque);
  ``Jdot qd`` by a forward difference of the Jacobian along ``qd``.

Each controller runs as

1. an ``@numba.njit`` function calling the kernels of ``rne.jit(panda)``,
   passed to ``rne.simulate``: the whole loop one compiled call;
2. the same controller as a Python callback calling ``rne.rnea``,
   ``rne.mass_matrix``, ``rne.fkine``, ``rne.jacobian`` (the pure loop, the
   compiled forward dynamics);
3. a Python loop on Pinocchio (``pin.rnea``, ``pin.crba``, frame Jacobians,
   ``pin.aba``), the same RK4 written out.

Reports the wall time (best of a few runs, compiles excluded and reported
apart), the time per controller call, and the largest difference of the
three trajectories.  Writes ``controllers.md`` into ``benchmarks/results/`` (or
``--out``); ``--check`` is a run of seconds (reduced duration).

    python benchmarks/bench_controllers.py [--check] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
from common import RESULTS, machine, pinocchio_model, run_with_own_cache, table, tier, write  # noqa: E402

import rne  # noqa: E402

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
TCP = "panda_hand_tcp"
Q_HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
#: The joint target's amplitude [rad] and frequency [rad/s]; the hand's circle: radius [m], frequency [rad/s].
AMPLITUDE, OMEGA = np.array([0.3, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3]), 2.0
RADIUS, OMEGA_X = 0.05, 3.0
#: Gains: joint space 400 / 40 (20 rad/s, critically damped), task space 400 / 40, null space 25 / 10.
KP, KD, KP_X, KD_X, KP_N, KD_N = 400.0, 40.0, 400.0, 40.0, 25.0, 10.0
EPS = 1e-7                                   # the step of Jdot qd's forward difference [s]


def panda():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return rne.models.load("panda").reduced(lock=FINGERS)


def start(model):
    """The start state: a little off the joint target, at rest; and the circle's centre (the hand at home)."""
    q0 = Q_HOME + 0.05
    centre = rne.fkine(model, Q_HOME, link=TCP)[:3, 3] - np.array([RADIUS, 0.0, 0.0])
    return q0, np.zeros(model.n), centre


# ------------------------------------------------------------------ 1. numba controllers on rne.jit
def numba_controllers(model, centre):
    """``(computed_torque, operational_space)``: ``@numba.njit`` functions ``torque(t, q, qd) -> tau``."""
    import numba

    k = rne.jit(model, link=TCP)
    rnea, mass, fkine, jacobian = k.rnea, k.mass_matrix, k.fkine, k.jacobian
    n = model.n
    q_home, amp, c = Q_HOME.copy(), AMPLITUDE.copy(), centre.copy()

    @numba.njit
    def computed_torque(t, q, qd):
        s, co = np.sin(OMEGA * t), np.cos(OMEGA * t)
        e = q_home + amp * s - q
        ed = amp * OMEGA * co - qd
        tau = np.empty(n)
        rnea(q, qd, -amp * OMEGA**2 * s + KP * e + KD * ed, tau)
        return tau

    @numba.njit
    def operational_space(t, q, qd):
        qd = np.ascontiguousarray(qd)                               # '@' wants contiguous arrays
        s, co = np.sin(OMEGA_X * t), np.cos(OMEGA_X * t)
        x_d = c + RADIUS * np.array([co, s, 0.0])
        xd_d = RADIUS * OMEGA_X * np.array([-s, co, 0.0])
        xdd_d = -RADIUS * OMEGA_X**2 * np.array([co, s, 0.0])
        T, J6, J6b = np.empty((4, 4)), np.empty((6, n)), np.empty((6, n))
        M = np.empty((n, n))
        fkine(q, T)
        jacobian(q, J6)
        jacobian(q + EPS * qd, J6b)
        mass(q, M)
        J = J6[:3].copy()
        jdqd = (J6b[:3] - J) @ qd / EPS
        a_x = xdd_d + KP_X * (x_d - T[:3, 3]) + KD_X * (xd_d - J @ qd) - jdqd
        MiJt = np.linalg.solve(M, J.T)                              # M^-1 J^T
        Jbar = MiJt @ np.linalg.inv(J @ MiJt)                       # dynamically consistent inverse
        qdd0 = KP_N * (q_home - q) - KD_N * qd
        qdd = Jbar @ a_x + qdd0 - Jbar @ (J @ qdd0)
        tau = np.empty(n)
        rnea(q, qd, qdd, tau)
        return tau

    return computed_torque, operational_space


# ------------------------------------------------------------------ 2. the same in Python on the public functions
def python_controllers(model, centre):
    n = model.n

    def computed_torque(t, q, qd):
        s, co = np.sin(OMEGA * t), np.cos(OMEGA * t)
        e = Q_HOME + AMPLITUDE * s - q
        ed = AMPLITUDE * OMEGA * co - qd
        return rne.rnea(model, q, qd, -AMPLITUDE * OMEGA**2 * s + KP * e + KD * ed)

    def operational_space(t, q, qd):
        s, co = np.sin(OMEGA_X * t), np.cos(OMEGA_X * t)
        x_d = centre + RADIUS * np.array([co, s, 0.0])
        xd_d = RADIUS * OMEGA_X * np.array([-s, co, 0.0])
        xdd_d = -RADIUS * OMEGA_X**2 * np.array([co, s, 0.0])
        x = rne.fkine(model, q, link=TCP)[:3, 3]
        J = rne.jacobian(model, q, link=TCP)[:3]
        jdqd = (rne.jacobian(model, q + EPS * qd, link=TCP)[:3] - J) @ qd / EPS
        M = rne.mass_matrix(model, q)
        a_x = xdd_d + KP_X * (x_d - x) + KD_X * (xd_d - J @ qd) - jdqd
        MiJt = np.linalg.solve(M, J.T)
        Jbar = MiJt @ np.linalg.inv(J @ MiJt)
        qdd0 = KP_N * (Q_HOME - q) - KD_N * qd
        qdd = Jbar @ a_x + qdd0 - Jbar @ (J @ qdd0)
        return rne.rnea(model, q, qd, qdd)

    assert n == len(Q_HOME)
    return computed_torque, operational_space


# ------------------------------------------------------------------ 3. a Python loop on Pinocchio
def pinocchio_runs(model, centre):
    """``{name: run(q0, qd0, duration, h) -> (T, q)}``: RK4 in Python on Pinocchio; None without Pinocchio."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    _, pm = pinocchio_model("panda", lock=FINGERS)             # the same URDF, its frames kept
    data = pm.createData()
    viscous = np.asarray(model.viscous, float)                  # the URDF's damping: rne's viscous friction
    fid = pm.getFrameId(TCP)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def computed_torque(t, q, qd):
        s, co = np.sin(OMEGA * t), np.cos(OMEGA * t)
        e = Q_HOME + AMPLITUDE * s - q
        ed = AMPLITUDE * OMEGA * co - qd
        return pin.rnea(pm, data, q, qd, -AMPLITUDE * OMEGA**2 * s + KP * e + KD * ed) + viscous * qd

    def jac(q):
        pin.computeJointJacobians(pm, data, q)
        pin.updateFramePlacements(pm, data)
        return pin.getFrameJacobian(pm, data, fid, frame)[:3].copy(), data.oMf[fid].translation.copy()

    def operational_space(t, q, qd):
        s, co = np.sin(OMEGA_X * t), np.cos(OMEGA_X * t)
        x_d = centre + RADIUS * np.array([co, s, 0.0])
        xd_d = RADIUS * OMEGA_X * np.array([-s, co, 0.0])
        xdd_d = -RADIUS * OMEGA_X**2 * np.array([co, s, 0.0])
        J, x = jac(q)
        jdqd = (jac(q + EPS * qd)[0] - J) @ qd / EPS
        M = pin.crba(pm, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        a_x = xdd_d + KP_X * (x_d - x) + KD_X * (xd_d - J @ qd) - jdqd
        MiJt = np.linalg.solve(M, J.T)
        Jbar = MiJt @ np.linalg.inv(J @ MiJt)
        qdd0 = KP_N * (Q_HOME - q) - KD_N * qd
        qdd = Jbar @ a_x + qdd0 - Jbar @ (J @ qdd0)
        return pin.rnea(pm, data, q, qd, qdd) + viscous * qd

    def runner(controller):
        def rate(t, q, qd):
            tau = controller(t, q, qd)
            return qd, pin.aba(pm, data, q, qd, tau - viscous * qd)

        def run(q0, qd0, duration, h):
            steps = int(round(duration / h))
            q, qd = q0.astype(float).copy(), qd0.astype(float).copy()
            Q = np.empty((steps + 1, len(q)))
            Q[0] = q
            for k in range(steps):
                t = k * h
                k1q, k1v = rate(t, q, qd)
                k2q, k2v = rate(t + h / 2, q + h / 2 * k1q, qd + h / 2 * k1v)
                k3q, k3v = rate(t + h / 2, q + h / 2 * k2q, qd + h / 2 * k2v)
                k4q, k4v = rate(t + h, q + h * k3q, qd + h * k3v)
                q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
                qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                Q[k + 1] = q
            return np.arange(steps + 1) * h, Q
        return run

    return {"computed torque": runner(computed_torque), "operational space": runner(operational_space)}


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="a run of seconds: 0.05 s of simulated time, one repeat")
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    duration, h = (0.05, 1e-3) if args.quick else (2.0, 1e-3)
    repeat = 1 if args.quick else 3
    calls = 4 * int(round(duration / h))                    # RK4: the controller at every stage
    print("\n".join(machine()))
    model = panda()
    q0, qd0, centre = start(model)
    rows, compile_lines, res = [], [], {}
    python = python_controllers(model, centre)
    if tier():
        t0 = time.perf_counter()
        fast = numba_controllers(model, centre)
        compile_lines.append(f"`rne.jit(panda)` (seven kernels): {time.perf_counter() - t0:.1f} s")
    pins = pinocchio_runs(model, centre)
    for i, name in enumerate(("computed torque", "operational space")):
        runs = {}
        if tier():
            t0 = time.perf_counter()
            rne.simulate(model, q0, qd0, 2 * h, torque=fast[i], dt=h)        # step, loop, callback: compiled now
            what = ("the loop module, the Panda's RK4 step and the controller" if i == 0 else
                    "the controller (np.linalg inside; the loop and the step are shared)")
            compile_lines.append(f"{name}: {what} compiled in {time.perf_counter() - t0:.1f} s")
            runs["numba controller on rne.jit, compiled loop"] = best(
                lambda: rne.simulate(model, q0, qd0, duration, torque=fast[i], dt=h).q, repeat)
        runs["Python controller on rne's public functions"] = best(
            lambda: rne.simulate(model, q0, qd0, duration, torque=python[i], dt=h).q, repeat)
        if pins is not None:
            runs["Python loop on Pinocchio"] = best(lambda: pins[name](q0, qd0, duration, h)[1], repeat)
        ref = next(iter(runs.values()))[1]
        fastest = min(t for t, _ in runs.values())
        for label, (t, q) in runs.items():
            rows.append([name, label, f"{t * 1e3:.1f}", f"{t / calls * 1e6:.2f}", f"{t / fastest:.1f}x",
                         f"{float(np.max(np.abs(q - ref))):.1e}"])
        res[name] = runs
    tracking = []
    if tier():
        tr = rne.simulate(model, q0, qd0, duration, torque=fast[0], dt=h)
        e = Q_HOME + AMPLITUDE * np.sin(OMEGA * tr.t)[:, None] - tr.q
        tracking.append(f"computed torque: joint error {np.abs(e[0]).max():.3f} rad at t = 0, "
                        f"{np.abs(e[-1]).max():.1e} rad at t = {tr.t[-1]:g} s")
        tr = rne.simulate(model, q0, qd0, duration, torque=fast[1], dt=h, every=10 * h)
        x = rne.fkine(model, tr.q, link=TCP)[:, :3, 3]
        x_d = centre + RADIUS * np.stack([np.cos(OMEGA_X * tr.t), np.sin(OMEGA_X * tr.t), 0 * tr.t], axis=1)
        err = np.linalg.norm(x - x_d, axis=1)
        tracking.append(f"operational space: hand position error {err[0] * 1e3:.1f} mm at t = 0, "
                        f"{err[-1] * 1e3:.2g} mm at t = {tr.t[-1]:g} s")
    lines = ["# Controllers in the loop: rne.jit against Python callbacks and Pinocchio", "",
             f"Measured {time.strftime('%Y-%m-%d')}.", "", *(f"- {line}" for line in machine()),
             f"- The Panda (7 joints, fingers locked), {duration:g} s of RK4 with dt = {h * 1e3:g} ms: "
             f"{calls} stages, the controller and the dynamics at each; best of {repeat}, compiles excluded",
             "", "Reproduce: `python benchmarks/bench_controllers.py`.", "",
             table(["controller", "run", "wall [ms]", "per stage: controller + dynamics [us]", "/ fastest",
                    "max |q - q_first| [rad]"], rows), ""]
    if compile_lines:
        lines += ["Compiles (a cold cache of this run's own):", "", *(f"- {c}" for c in compile_lines), ""]
    if tracking:
        lines += ["Tracking (the compiled runs):", "", *(f"- {c}" for c in tracking), ""]
    lines += ["The three runs of a controller integrate the same equations with the same RK4; the last column is "
              "their largest difference in joint angles over the run (round-off grown through the closed loop). "
              "The Python callback and the Pinocchio loop pay Python's cost per call (array building, a "
              "dozen NumPy calls) several times over the dynamics themselves; the numba controller runs inside "
              "the compiled loop and calls the machine code of the kernels directly.", ""]
    text = "\n".join(lines)
    path = write("controllers.md", text, args.out)
    print(text)
    print(f"written: {path}")
    return 0


if __name__ == "__main__":
    run_with_own_cache(main)
