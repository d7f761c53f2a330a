"""Per-call latency of rne's dynamics against Pinocchio, one state at a time; cold and warm starts.

Measures, side by side in one run:

* one call of rnea / bias / gravity / mass matrix / forward dynamics on the
  craig3, planar3, puma560 and UR5 scenes, on rne's two paths -- pure (the
  generated kernel on Python floats, ``RNE_BACKEND=numpy``) and compiled (the
  same kernel compiled by numba) -- beside the reference path
  (``kernel=False``) and Pinocchio's ``rnea`` / ``nonLinearEffects`` /
  ``computeGeneralizedGravity`` / ``crba`` / ``aba`` called from Python;
* one state held as a list, a tuple, a strided view, float32 or integers,
  against a contiguous float64 array (`INPUTS`);
* ``rne.simulate`` of the UR5 for 1 s (RK4, dt = 1 ms, recording every step),
  pure and compiled, against the same RK4 loop written in Python around
  ``pin.aba``;
* what a new process costs: import rne, load the UR5, one call, one batch of
  10^4 states, a 0.1 s simulation -- with an empty kernel cache (cold) and
  with the cache a first process filled (warm).

Every time is the minimum over many repeats, ours and Pinocchio's interleaved,
so that load from other processes hits both alike.  Prints the tables and
writes ``latency.md`` and ``latency.png`` into ``benchmarks/results/`` (or
``--out``).  ``--quick`` runs a smoke version in a few seconds.

Run:  python benchmarks/bench_latency.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

import rne  # noqa: E402
from common import (Pure, backend, best, compiled_model, machine, pinocchio_model, pure_model,  # noqa: E402
                    run_with_own_cache, tier)
from rne.codegen import cache  # noqa: E402

try:
    import pinocchio as pin
    from rne.urdf import to_pinocchio
except ImportError:  # pragma: no cover - the robots extra is missing
    pin = None

KINDS = ["rnea", "bias", "gravity", "mass", "fd"]


def scenes():
    out = {"craig3": rne.models.craig3(), "planar3": rne.models.planar3(),
           "puma560": rne.models.puma560(friction=False)}
    pms = {}
    if pin is not None:
        for name, m in out.items():
            pms[name] = to_pinocchio(m)
        if "ur5" in rne.models.available():
            out["ur5"], pms["ur5"] = pinocchio_model("ur5")
    return out, pms


def calls(m, pm, q, v, a):
    """(name, kind, call(model), Pinocchio's call) per algorithm."""
    rows = [
        ("rnea", "rnea", lambda m, **kw: rne.rnea(m, q, v, a, **kw)),
        ("bias", "bias", lambda m, **kw: rne.bias_torques(m, q, v, **kw)),
        ("gravity", "gravity", lambda m, **kw: rne.gravity_torques(m, q, **kw)),
        ("mass_matrix", "mass", lambda m, **kw: rne.mass_matrix(m, q, **kw)),
        ("forward_dynamics", "fd", lambda m, **kw: rne.forward_dynamics(m, q, v, a, **kw)),
    ]
    pins = [None] * 5
    if pm is not None:
        d = pm.createData()
        pins = [lambda: pin.rnea(pm, d, q, v, a), lambda: pin.nonLinearEffects(pm, d, q, v),
                lambda: pin.computeGeneralizedGravity(pm, d, q), lambda: pin.crba(pm, d, q),
                lambda: pin.aba(pm, d, q, v, a)]
    return [(name, kind, call, p) for (name, kind, call), p in zip(rows, pins)]


def latency_table(models, pms, quick):
    number, repeat = (3, 2) if quick else (400, 30)
    rows = []
    rng = np.random.default_rng(0)
    for name, m in models.items():
        q, v, a = rng.normal(size=(3, m.n))
        pure, (comp, _) = pure_model(m), compiled_model(m, KINDS)
        for algo, kind, call, p in calls(m, pms.get(name), q, v, a):
            fns = [Pure(lambda call=call: call(pure)), lambda call=call: call(comp),
                   lambda call=call: call(m, kernel=False)] + ([p] if p else [])
            t = best(fns, number, repeat)
            rows.append({"scene": name, "n": m.n, "algo": algo, "pure": t[0], "compiled": t[1] if tier() else None,
                         "generic": t[2], "pin": t[3] if p else None, "ops": cache.of(m).get(kind).ops})
    return rows


#: One state of the UR5 (or the Puma) as a caller may hold it: what each form costs against a contiguous
#: float64 array, through the public `rne.rnea` (the compiled entry point reads them all).
INPUTS = {
    "contiguous float64 array": lambda q: q,
    "list of floats": lambda q: q.tolist(),
    "tuple of floats": lambda q: tuple(q.tolist()),
    "column of a (n, 4) array": lambda q: np.repeat(q[:, None], 4, axis=1)[:, 1],
    "reversed view": lambda q: q[::-1].copy()[::-1],
    "float32 array": lambda q: q.astype(np.float32),
    "int64 array": lambda q: np.round(q).astype(np.int64),
    "int32 array": lambda q: np.round(q).astype(np.int32),
}


def inputs_table(models, quick):
    """`rne.rnea` on one state held as each of `INPUTS`, compiled and pure, against a contiguous float64 array.

    Also checks that each form gives the contiguous array's numbers (to float32 rounding for float32).
    """
    name = "ur5" if "ur5" in models else "puma560"
    m = models[name]
    q, v, a = np.random.default_rng(2).normal(size=(3, m.n))
    pure, (comp, _) = pure_model(m), compiled_model(m, ["rnea"])
    number, repeat = (3, 2) if quick else (2000, 30)
    rows = []
    for label, form in INPUTS.items():
        x = [form(y) for y in (q, v, a)]
        ref = rne.rnea(m, *(np.asarray(y, float) for y in x), kernel=False)
        got = rne.rnea(comp, *x)
        tol = 1e-5 if label.startswith("float32") else 1e-12
        if not np.allclose(got, ref, rtol=tol, atol=tol * np.abs(ref).max()):
            raise AssertionError(f"{label}: the compiled one-state call differs from the reference path")
        t = best([Pure(lambda x=x: rne.rnea(pure, *x)), lambda x=x: rne.rnea(comp, *x)], number, repeat)
        rows.append({"form": label, "pure": t[0], "compiled": t[1] if tier() else None})
    base = rows[0]
    for r in rows:
        r["pure_ratio"] = r["pure"] / base["pure"]
        r["compiled_ratio"] = r["compiled"] / base["compiled"] if r["compiled"] else None
    return {"scene": name, "rows": rows}


def pin_rk4(pm, q, v, duration, h):
    """The reference: an RK4 loop in Python around pin.aba, recording every step."""
    d = pm.createData()
    tau = np.zeros(pm.nv)
    return rk4_loop(lambda q, v: pin.aba(pm, d, q, v, tau).copy(), q, v, duration, h)


def rk4_loop(fd, q, v, duration, h, steps=None):
    """An RK4 loop in Python around ``fd(q, v) -> qdd``, recording every step."""
    steps = int(round(duration / h)) if steps is None else steps
    Q, V, A = [q], [v], []
    for _ in range(steps):
        k1 = fd(q, v)
        v2 = v + 0.5 * h * k1
        k2 = fd(q + 0.5 * h * v, v2)
        v3 = v + 0.5 * h * k2
        k3 = fd(q + 0.5 * h * v2, v3)
        v4 = v + h * k3
        k4 = fd(q + h * v3, v4)
        q = q + (h / 6) * (v + 2 * v2 + 2 * v3 + v4)
        v = v + (h / 6) * (k1 + 2 * k2 + 2 * k3 + k4)
        Q.append(q)
        V.append(v)
        A.append(k1)
    return np.array(Q), np.array(V)


def simulate_table(models, pms, quick):
    """UR5, RK4 with 1 ms steps, recording every step: rne pure and compiled, the RK4 loop on pin.aba."""
    if "ur5" not in models:
        return None
    m, pm = models["ur5"], pms["ur5"]
    duration, h = (0.02, 1e-3) if quick else (1.0, 1e-3)
    q0, v0 = np.random.default_rng(1).normal(size=(2, 6))
    pure, comp = pure_model(m), m.replace()
    if tier():
        with backend("numba"):                     # build the compiled step now, not inside a timing
            rne.simulate(comp, q0, v0, 0.01, dt=h)
    fns = [Pure(lambda: rne.simulate(pure, q0, v0, duration, dt=h, method="rk4")),
           lambda: rne.simulate(comp, q0, v0, duration, dt=h, method="rk4"),
           lambda: pin_rk4(pm, q0, v0, duration, h)]
    t = best(fns, number=1, repeat=2 if quick else 7)
    Q, _ = pin_rk4(pm, q0, v0, duration, h)
    traj = rne.simulate(comp, q0, v0, duration, dt=h, method="rk4")
    with backend("numpy"):
        ref = rne.simulate(pure, q0, v0, duration, dt=h, method="rk4").q
    same = float(np.max(np.abs(ref - traj.q)))
    return {"duration": duration, "dt": h, "pure": t[0], "compiled": t[1] if tier() else None, "pin": t[2],
            "err": float(np.max(np.abs(traj.q[-1] - Q[-1]))), "same": same}


_START = """
import time
t0 = time.perf_counter()
import numpy as np, rne
model = rne.models.load("ur5")
q = np.full(6, 0.3)
rne.rnea(model, q, q, q)
Q = np.random.default_rng(0).normal(size=(10_000, 6))
rne.rnea(model, Q, Q, Q)
rne.simulate(model, q, np.zeros(6), 0.1, dt=1e-3)
print(time.perf_counter() - t0)
"""


def start_table(quick):
    """Wall time of a new process: import, load the UR5, one call, a 1e4 batch, a 0.1 s simulation.

    Cold: an empty kernel cache, the default policy (compiles only what pays)
    and ``RNE_BACKEND=numba`` (compiles everything the run uses); warm: the
    same processes again, on the cache the first ones filled.
    """
    rows = []
    runs = 1 if quick else 3
    with tempfile.TemporaryDirectory(prefix="rne-start-") as tmp:
        for label, extra in (("pure (RNE_BACKEND=numpy)", {"RNE_BACKEND": "numpy"}), ("default", {}),
                             ("RNE_BACKEND=numba", {"RNE_BACKEND": "numba"})):
            if not tier() and label != "pure (RNE_BACKEND=numpy)":
                continue
            env = {k: v for k, v in os.environ.items() if k != "RNE_BACKEND"}
            env.update(extra, RNE_CACHE_DIR=os.path.join(tmp, label.split()[0]),
                       PYTHONPATH=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
            times = []
            for _ in range(1 + runs):
                res = subprocess.run([sys.executable, "-c", _START], env=env, capture_output=True, text=True,
                                     check=True)
                times.append(float(res.stdout.strip().splitlines()[-1]))
            rows.append({"label": label, "cold": times[0], "warm": min(times[1:])})
    return rows


_RTB_SNIPPET = r"""
import json, timeit, warnings
warnings.filterwarnings("ignore")
import numpy as np, roboticstoolbox as rtb
r = rtb.models.DH.Puma560()
q = r.qn + 0.1
qd, qdd = np.random.default_rng(0).normal(size=(2, 6))
def T(f, n):
    return min(timeit.repeat(f, number=n, repeat=REPEAT)) / n
print(json.dumps({"version": rtb.__version__,
                  "rnea": T(lambda: r.rne(q, qd, qdd), NUMBER),
                  "forward_dynamics": T(lambda: r.accel(q, qd, qdd), NUMBER),
                  "mass_matrix": T(lambda: r.inertia(q), NUMBER), "gravity": T(lambda: r.gravload(q), NUMBER)}))
"""


def corke_table(python, quick):
    """Corke's toolbox on its Puma560, in ``python`` (an interpreter that has it), against rne's puma560."""
    import json
    import subprocess

    if not python:
        try:
            import roboticstoolbox  # noqa: F401

            python = sys.executable
        except ImportError:
            return None
    number, repeat = (5, 2) if quick else (200, 15)
    code = _RTB_SNIPPET.replace("REPEAT", str(repeat)).replace("NUMBER", str(number))
    try:
        res = json.loads(subprocess.run([python, "-c", code], capture_output=True, text=True, timeout=600,
                                        check=True).stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError) as exc:
        print(f"roboticstoolbox run failed: {exc}")
        return None
    m = rne.models.puma560()
    q = rne.models.puma560.qn + 0.1
    qd, qdd = np.random.default_rng(0).normal(size=(2, 6))
    pure, (comp, _) = pure_model(m), compiled_model(m, KINDS)
    ours = {"rnea": lambda m: rne.rnea(m, q, qd, qdd),
            "forward_dynamics": lambda m: rne.forward_dynamics(m, q, qd, qdd),
            "mass_matrix": lambda m: rne.mass_matrix(m, q), "gravity": lambda m: rne.gravity_torques(m, q)}
    rows = []
    for algo, fn in ours.items():
        t = best([Pure(lambda fn=fn: fn(pure)), lambda fn=fn: fn(comp)], number, repeat)
        rows.append({"algo": algo, "pure": t[0], "compiled": t[1] if tier() else None, "rtb": res[algo]})
    return {"version": res["version"], "rows": rows}


#: The goals' verdict where the compiled tier is off.
OFF = "not measured: the compiled tier is off (numba not installed, or RNE_BACKEND=numpy)"


def goals(lat, sim, start, inputs=None):
    def row(scene, algo):
        return next((r for r in lat if r["scene"] == scene and r["algo"] == algo), None)

    out = []
    for scene, algo, ref in (("ur5", "rnea", "pin.rnea"), ("ur5", "forward_dynamics", "pin.aba"),
                             ("planar3", "rnea", "pin.rnea")):
        r = row(scene, algo)
        if r is None or r["pin"] is None:
            continue
        if r["compiled"] is None:
            out.append((f"{scene} `{algo}` one call, compiled", "-", f"{ref} {r['pin'] * 1e6:.2f} us", "-", "<= 1.0x",
                        OFF))
            continue
        ratio = r["compiled"] / r["pin"]
        out.append((f"{scene} `{algo}` one call, compiled", f"{r['compiled'] * 1e6:.2f} us",
                    f"{ref} {r['pin'] * 1e6:.2f} us", f"{ratio:.2f}x", "<= 1.0x", "yes" if ratio <= 1.0 else "no"))
    if sim and not sim["compiled"]:
        out.append((f"ur5 `simulate` {sim['duration']:g} s RK4 dt = 1 ms, compiled", "-",
                    f"RK4 loop on pin.aba {sim['pin'] * 1e3:.1f} ms", "-", ">= 10x faster", OFF))
    if sim and sim["compiled"]:
        ratio = sim["pin"] / sim["compiled"]
        out.append((f"ur5 `simulate` {sim['duration']:g} s RK4 dt = 1 ms, compiled", f"{sim['compiled'] * 1e3:.2f} ms",
                    f"RK4 loop on pin.aba {sim['pin'] * 1e3:.1f} ms", f"{ratio:.1f}x faster", ">= 10x faster",
                    "yes" if ratio >= 10 else "no"))
    for r in (inputs or {}).get("rows", [])[1:-1]:            # every form the entry point reads itself (not int32)
        if r["compiled"]:
            out.append((f"one state as a {r['form']}, compiled, against a contiguous array",
                        f"{r['compiled'] * 1e6:.2f} us", "-", f"{r['compiled_ratio']:.2f}x", "<= 2x",
                        "yes" if r["compiled_ratio"] <= 2 else "no"))
    for r in start:
        if r["label"] == "default":
            out.append(("new process, warm cache: import, UR5, one call, 1e4 batch, 0.1 s simulation",
                        f"{r['warm']:.2f} s", "-", "-", "<= 1.5 s", "yes" if r["warm"] <= 1.5 else "no"))
    return out


def markdown(info, lat, sim, start, goal_rows, corke=None, inputs=None):
    L = ["# Per-call latency: rne (pure and compiled) against Pinocchio", ""]
    L += [f"- {line}" for line in info]
    L += ["", "Reproduce: `python benchmarks/bench_latency.py` (add `--quick` for a smoke run).", ""]
    L += ["## Latency goals", "", "| goal | rne | reference | ratio | target | met |", "|---|---|---|---|---|---|"]
    L += ["| " + " | ".join(r) + " |" for r in goal_rows]
    L += ["", "## One call [us] (float64; minimum over repeats)", "",
          "pure: the kernel on Python floats (`RNE_BACKEND=numpy`); compiled: the same kernel compiled; "
          "reference: `kernel=False`, the algorithm itself on NumPy rows.", "",
          "| scene | n | algorithm | rne pure | rne compiled | rne reference | pinocchio | compiled / pin | pure / pin "
          "| kernel ops |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in lat:
        p = f"{r['pin'] * 1e6:.2f}" if r["pin"] else "-"
        c = f"{r['compiled'] * 1e6:.2f}" if r["compiled"] else "-"
        cr = f"{r['compiled'] / r['pin']:.2f}x" if r["pin"] and r["compiled"] else "-"
        pr = f"{r['pure'] / r['pin']:.1f}x" if r["pin"] else "-"
        L.append(f"| {r['scene']} | {r['n']} | {r['algo']} | {r['pure'] * 1e6:.2f} | {c} | {r['generic'] * 1e6:.1f} "
                 f"| {p} | {cr} | {pr} | {r['ops']} |")
    if corke:
        L += ["", f"## Corke's toolbox (roboticstoolbox-python {corke['version']}, its Puma560, run in its own "
              "environment on the same machine, right after) [us]", "",
              "| algorithm | rne pure | rne compiled | roboticstoolbox | rtb / rne pure | rtb / rne compiled |",
              "|---|---|---|---|---|---|"]
        names = {"rnea": "rne", "forward_dynamics": "accel", "mass_matrix": "inertia", "gravity": "gravload"}
        for r in corke["rows"]:
            c = r["compiled"]
            cells = [f"{r['algo']} vs `{names[r['algo']]}`", f"{r['pure'] * 1e6:.2f}", f"{c * 1e6:.2f}" if c else "-",
                     f"{r['rtb'] * 1e6:.2f}", f"{r['rtb'] / r['pure']:.1f}x", f"{r['rtb'] / c:.0f}x" if c else "-"]
            L.append("| " + " | ".join(cells) + " |")
    else:
        L += ["", "Corke's roboticstoolbox-python is not installed for this run (see `--rtb-python`): not measured."]
    if inputs:
        L += ["", f"## One state as the caller holds it ({inputs['scene']} `rne.rnea`) [us]", "",
              "The compiled entry point reads float64, float32 and int64 arrays of any strides and lists and tuples "
              "of one state directly; other dtypes (int32 here) get one NumPy conversion first.", "",
              "| input | rne compiled | / contiguous | rne pure | / contiguous |", "|---|---|---|---|---|"]
        for r in inputs["rows"]:
            c = f"{r['compiled'] * 1e6:.2f} | {r['compiled_ratio']:.2f}x" if r["compiled"] else "- | -"
            L.append(f"| {r['form']} | {c} | {r['pure'] * 1e6:.2f} | {r['pure_ratio']:.2f}x |")
    if sim:
        c = f"{sim['compiled'] * 1e3:.2f} ms ({sim['pin'] / sim['compiled']:.0f}x faster)" if sim["compiled"] else "-"
        L += ["", "## Simulation", "",
              f"UR5, {sim['duration']:g} s, RK4, dt = {sim['dt'] * 1e3:g} ms, recording every step: "
              f"`rne.simulate` pure {sim['pure'] * 1e3:.1f} ms, compiled {c}; a Python RK4 loop around `pin.aba` "
              f"{sim['pin'] * 1e3:.1f} ms. Final |q - q_pin| = {sim['err']:.1e} rad; compiled and pure runs differ "
              f"by at most {sim['same']:.1e} rad."]
    if start:
        L += ["", "## A new process", "",
              "Wall time of `python -c` that imports rne, loads the UR5, makes one call, one call on 10^4 states "
              "and a 0.1 s simulation; cold: empty kernel cache; warm: the same again on the cache the first "
              "process filled (best of 3).", "", "| policy | cold [s] | warm [s] |", "|---|---|---|"]
        L += [f"| {r['label']} | {r['cold']:.2f} | {r['warm']:.2f} |" for r in start]
    return "\n".join(L) + "\n"


def plot(path, lat):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(13, 5))
    rows = [r for r in lat if r["pin"]]
    labels = [f"{r['scene']}\n{r['algo'].replace('forward_dynamics', 'fd').replace('mass_matrix', 'M')}" for r in rows]
    x = np.arange(len(rows))
    w = 0.27
    ax.bar(x - w, [r["pure"] * 1e6 for r in rows], w, label="rne pure (Python floats)")
    if rows and rows[0]["compiled"]:
        ax.bar(x, [r["compiled"] * 1e6 for r in rows], w, label="rne compiled")
    ax.bar(x + w, [r["pin"] * 1e6 for r in rows], w, label="pinocchio from Python")
    ax.set_yscale("log")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set_ylabel("one call [us]")
    ax.set_title("Latency of one call (float64)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="smoke run in a few seconds (checks the figures are finite)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    ap.add_argument("--rtb-python", default=os.environ.get("RNE_RTB_PYTHON"),
                    help="a Python interpreter with roboticstoolbox-python installed (if not this one)")
    args = ap.parse_args(argv)
    info = machine()
    models, pms = scenes()
    lat = latency_table(models, pms, args.quick)
    inputs = inputs_table(models, args.quick)
    sim = simulate_table(models, pms, args.quick)
    start = start_table(args.quick) if not args.quick else []
    goal_rows = goals(lat, sim, start, inputs)
    corke = corke_table(args.rtb_python, args.quick)
    if corke:
        info.append(f"roboticstoolbox {corke['version']} (separate environment)")
    md = markdown(info, lat, sim, start, goal_rows, corke, inputs)
    print(md)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "latency.md"), "w") as fh:
        fh.write(md)
    try:
        plot(os.path.join(args.out, "latency.png"), lat)
    except ImportError:
        print("matplotlib not installed: no plot")
    return 0


if __name__ == "__main__":
    run_with_own_cache(main)
