"""Forward kinematics and Jacobians: one call and batches, against Pinocchio.

``rne.fkine`` and ``rne.jacobian`` run generated kernels like the dynamics (the
link, the tool and the axes of the rows folded into the code).  Measured side
by side, interleaved, minimum over repeats:

* one call (a 1-D ``q``, float64) on planar3, the UR5 and the Panda (fingers
  locked): the last link in base axes, the Panda's ``panda_hand_tcp`` frame in
  its own axes; rne's pure kernel, its compiled kernel (the last link, where
  numba is installed), rne's reference path
  (``kernel=False``: the algorithm on NumPy rows) and Pinocchio from Python
  (``forwardKinematics`` + ``updateFramePlacement``, ``computeFrameJacobian``);
* a batch of N = 10^4 states: kernel and reference path per state, and a
  Python loop of the Pinocchio calls.

Prints the tables and writes ``kinematics.md`` into ``benchmarks/results/``
(or ``--out``).  ``--quick`` runs a smoke version in seconds.

Run:  python benchmarks/bench_kinematics.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

import rne  # noqa: E402
from common import Pure, backend, best, compiled_model, machine, pinocchio_model, pure_model, tier  # noqa: E402
from rne.codegen import cache  # noqa: E402

try:
    import pinocchio as pin
    from rne.urdf import to_pinocchio
except ImportError:  # pragma: no cover - the robots extra is missing
    pin = None


def compiled(m, frame):
    """A copy of ``m`` with its compiled last-link kernels (None: no tier, or a named frame)."""
    return compiled_model(m, ["fkine", "jacobian"])[0] if tier() and frame is None else None


def scenes():
    """(name, rne model, pinocchio model or None, frame name or None, pinocchio frame id)."""
    out = []
    m = rne.models.planar3()
    out.append(("planar3", m, to_pinocchio(m) if pin else None, None))
    if pin is not None and "ur5" in rne.models.available():
        m, pm = pinocchio_model("ur5")
        out.append(("ur5", m, pm, None))
        m, pm = pinocchio_model("panda", lock=["panda_finger_joint1", "panda_finger_joint2"])
        out.append(("panda", m, pm, None))
        out.append(("panda", m, pm, "panda_hand_tcp"))
    return out


def _pin_calls(pm, frame):
    """Pinocchio's fkine and Jacobian of the last joint or of a named frame, timed; and the same
    in rne's axes (base axes for the last joint, the frame's own for a named frame), for the check."""
    d = pm.createData()
    if frame is None:
        j = pm.njoints - 1

        def J(q):
            pin.computeJointJacobians(pm, d, q)
            return pin.getJointJacobian(pm, d, j, pin.LOCAL_WORLD_ALIGNED)

        return (lambda q: (pin.forwardKinematics(pm, d, q), d.oMi[j].homogeneous)[1],
                lambda q: pin.computeJointJacobian(pm, d, q, j), J)
    f = pm.getFrameId(frame)
    Jf = lambda q: pin.computeFrameJacobian(pm, d, q, f, pin.LOCAL)  # noqa: E731
    return (lambda q: (pin.forwardKinematics(pm, d, q), pin.updateFramePlacement(pm, d, f).homogeneous)[1], Jf, Jf)


def one_call(quick):
    number, repeat = (3, 2) if quick else (300, 25)
    rows = []
    rng = np.random.default_rng(0)
    for name, model, pm, frame in scenes():
        q = rng.uniform(-1.5, 1.5, model.n)
        m, fast = pure_model(model), compiled(model, frame)
        axes = "base" if frame is None else "tool"
        fk, jac = Pure(lambda: rne.fkine(m, q, frame)), Pure(lambda: rne.jacobian(m, q, frame, axes))
        fk_ref, jac_ref = ((lambda: rne.fkine(m, q, frame, kernel=False)),
                           (lambda: rne.jacobian(m, q, frame, axes, kernel=False)))
        fk_fast, jac_fast = (lambda: rne.fkine(fast, q)), (lambda: rne.jacobian(fast, q))
        pins = _pin_calls(pm, frame) if pm is not None else (None, None, None)
        for algo, ours, ref, quick_, p, check in (("fkine", fk, fk_ref, fk_fast, pins[0], pins[0]),
                                                  ("jacobian", jac, jac_ref, jac_fast, pins[1], pins[2])):
            for _ in range(4):
                ours()                                  # past the kernel's generation (the third call of a frame)
            fns = [ours, ref] + ([quick_] if fast is not None else []) + ([lambda: p(q)] if p else [])
            t = best(fns, number, repeat)
            t_fast = t.pop(2) if fast is not None else None
            ok = f"{np.max(np.abs(ours() - check(q))):.1e}" if check is not None else ""
            if check is not None and fast is not None:
                ok = f"{max(float(ok), np.max(np.abs(quick_() - check(q)))):.1e}"
            axes_note = ", its own axes" if frame and algo == "jacobian" else ""
            rows.append({"scene": name, "n": m.n, "what": f"{algo}({frame or 'last link'}{axes_note})",
                         "ours": t[0], "ref": t[1], "fast": t_fast, "pin": t[2] if p else None, "err": ok})
    return rows


def batches(quick):
    N = 200 if quick else 10_000
    rows = []
    rng = np.random.default_rng(1)
    for name, model, pm, frame in scenes():
        if frame is not None:
            continue
        m, fast = pure_model(model), compiled(model, frame)
        Q = rng.uniform(-1.5, 1.5, (N, m.n))
        pins = _pin_calls(pm, None) if pm is not None else (None, None, None)
        for algo, fn, p in (("fkine", rne.fkine, pins[0]), ("jacobian", rne.jacobian, pins[1])):
            fns = [Pure(lambda: fn(m, Q, kernel=True)), lambda: fn(m, Q, kernel=False)]
            fns += [lambda: fn(fast, Q)] if fast is not None else []
            if p is not None:
                fns.append(lambda: [p(x) for x in Q])
            t = best(fns, 1, 2 if quick else 5)
            t_fast = t.pop(2) if fast is not None else None
            with backend("numpy"):
                ops = cache.of(m).get(algo).ops
            rows.append({"scene": name, "algo": algo, "N": N, "kernel": t[0] / N, "ref": t[1] / N,
                         "fast": t_fast / N if t_fast else None, "pin": t[2] / N if p else None, "ops": ops})
    return rows


def markdown(info, single, batch):
    L = ["# Kinematics: `fkine` and `jacobian` against Pinocchio", ""]
    L += [f"- {line}" for line in info]
    L += ["", "Reproduce: `python benchmarks/bench_kinematics.py` (add `--quick` for a smoke run).", "",
          "## One call [us] (1-D q, float64; minimum over repeats, interleaved)", "",
          "The kernel is generated at a frame's third call (earlier calls take the reference path); "
          "the times are those of the calls after it.", "",
          "| scene | n | call | rne pure (kernel) | rne reference path | rne compiled | pinocchio | pure / pin | "
          "compiled / pin | max abs diff to pinocchio |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in single:
        p = f"{r['pin'] * 1e6:.2f}" if r["pin"] else "-"
        f = f"{r['fast'] * 1e6:.2f}" if r["fast"] else "-"
        ratio = f"{r['ours'] / r['pin']:.1f}x" if r["pin"] else "-"
        fratio = f"{r['fast'] / r['pin']:.2f}x" if r["pin"] and r["fast"] else "-"
        L.append(f"| {r['scene']} | {r['n']} | `{r['what']}` | {r['ours'] * 1e6:.2f} | {r['ref'] * 1e6:.1f} | {f} "
                 f"| {p} | {ratio} | {fratio} | {r['err'] or '-'} |")
    L += ["", "Pinocchio: `forwardKinematics` then the placement (`oMi`, or `updateFramePlacement`), and "
          "`computeJointJacobian` / `computeFrameJacobian` (its LOCAL axes), called from Python.", "",
          "## Batches [us per state]", "",
          "| scene | function | N | pure kernel | reference path | compiled | pinocchio loop | kernel ops |",
          "|---|---|---|---|---|---|---|---|"]
    for r in batch:
        p = f"{r['pin'] * 1e6:.2f}" if r["pin"] else "-"
        f = f"{r['fast'] * 1e6:.3f}" if r["fast"] else "-"
        L.append(f"| {r['scene']} | {r['algo']} | {r['N']} | {r['kernel'] * 1e6:.2f} | {r['ref'] * 1e6:.2f} | {f} "
                 f"| {p} | {r['ops']} |")
    L += ["", "*pure*: the generated kernel on Python floats / NumPy rows (`RNE_BACKEND=numpy`); *compiled*: "
          "the same kernel compiled by numba (`rne[fast]`, built ahead with `rne.compile`; named frames are "
          "compiled on demand like any kind, not timed here)."]
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="smoke run in seconds (checks the figures are finite)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    md = markdown(machine(), one_call(args.quick), batches(args.quick))
    print(md)
    print(f"({time.perf_counter() - t0:.0f} s)")
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "kinematics.md"), "w") as fh:
        fh.write(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
