"""Per-call latency of rne's dynamics against Pinocchio, one state at a time.

Measures, side by side in one run:

* one call of rnea / bias / gravity / mass matrix / forward dynamics on the
  craig3, planar3, puma560 and UR5 scenes: rne's specialized kernel (the
  default), rne's generic path (``kernel=False``) and Pinocchio's
  ``rnea`` / ``nonLinearEffects`` / ``computeGeneralizedGravity`` / ``crba`` /
  ``aba`` called from Python;
* ``rne.simulate`` of the UR5 for 1 s (RK4, dt = 1 ms) against the same RK4
  loop written in Python around ``pin.aba``;
* the cost per state against batch size N for the kernel and the generic path
  (a batch runs in chunks of `rne._checks.CHUNK` states).

Every time is the minimum over many repeats, ours and Pinocchio's interleaved,
so that load from other processes hits both alike.  Prints the tables and
writes ``latency.md`` and ``latency.png`` into ``benchmarks/results/`` (or
``--out``).  ``--quick`` runs a smoke version in a few seconds.

Run:  python benchmarks/bench_latency.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import timeit

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

import rne  # noqa: E402
from common import machine, pinocchio_model  # noqa: E402
from rne.codegen import cache, kernels, policy  # noqa: E402

try:
    import pinocchio as pin
    from rne.urdf import to_pinocchio
except ImportError:  # pragma: no cover - the robots extra is missing
    pin = None


def best(fns, number, repeat, budget=2e-3):
    """Minimum seconds per call of each function, the functions interleaved.

    Each function runs ``number`` calls per repeat, fewer for slow ones so that
    a repeat takes about ``budget`` seconds.
    """
    numbers = []
    for fn in fns:
        t0 = time.perf_counter()
        fn()
        numbers.append(max(1, min(number, int(budget / max(time.perf_counter() - t0, 1e-9)))))
    times = [float("inf")] * len(fns)
    for _ in range(repeat):
        for i, fn in enumerate(fns):
            t = timeit.timeit(fn, number=numbers[i]) / numbers[i]
            times[i] = min(times[i], t)
    return times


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
    """(name, ours, generic, pinocchio) per algorithm."""
    rows = [
        ("rnea", lambda: rne.rnea(m, q, v, a), lambda: rne.rnea(m, q, v, a, kernel=False)),
        ("bias", lambda: rne.bias_torques(m, q, v), lambda: rne.bias_torques(m, q, v, kernel=False)),
        ("gravity", lambda: rne.gravity_torques(m, q), lambda: rne.gravity_torques(m, q, kernel=False)),
        ("mass_matrix", lambda: rne.mass_matrix(m, q), lambda: rne.mass_matrix(m, q, kernel=False)),
        ("forward_dynamics", lambda: rne.forward_dynamics(m, q, v, a),
         lambda: rne.forward_dynamics(m, q, v, a, kernel=False)),
    ]
    pins = [None] * 5
    if pm is not None:
        d = pm.createData()
        pins = [lambda: pin.rnea(pm, d, q, v, a), lambda: pin.nonLinearEffects(pm, d, q, v),
                lambda: pin.computeGeneralizedGravity(pm, d, q), lambda: pin.crba(pm, d, q),
                lambda: pin.aba(pm, d, q, v, a)]
    return [(name, ours, gen, p) for (name, ours, gen), p in zip(rows, pins)]


def latency_table(models, pms, quick):
    number, repeat = (3, 2) if quick else (400, 30)
    rows = []
    rng = np.random.default_rng(0)
    for name, m in models.items():
        q, v, a = rng.normal(size=(3, m.n))
        for algo, ours, gen, p in calls(m, pms.get(name), q, v, a):
            ours()
            fns = [ours, gen] + ([p] if p else [])
            t = best(fns, number, repeat)
            rows.append({"scene": name, "n": m.n, "algo": algo, "ours": t[0], "generic": t[1],
                         "pin": t[2] if p else None, "ops": cache.of(m).get(_KIND[algo]).ops})
    return rows


_KIND = {"rnea": "rnea", "bias": "bias", "gravity": "gravity", "mass_matrix": "mass", "forward_dynamics": "fd"}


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
    if "ur5" not in models:
        return None
    m, pm = models["ur5"], pms["ur5"]
    duration, h = (0.02, 1e-3) if quick else (1.0, 1e-3)
    q0, v0 = np.random.default_rng(1).normal(size=(2, 6))
    rne.simulate(m, q0, v0, 0.01, dt=h)
    runs = 2 if quick else 7
    ours, ref, generic = float("inf"), float("inf"), float("inf")
    for _ in range(runs):
        t0 = time.perf_counter()
        traj = rne.simulate(m, q0, v0, duration, dt=h, method="rk4")
        t1 = time.perf_counter()
        Q, V = pin_rk4(pm, q0, v0, duration, h)
        t2 = time.perf_counter()
        ours, ref = min(ours, t1 - t0), min(ref, t2 - t1)
    # the generic path: the same loop through forward_dynamics(kernel=False)
    zero = np.zeros(m.n)
    fd = lambda q, v: rne.forward_dynamics(m, q, v, zero, kernel=False)  # noqa: E731
    total = int(round(duration / h))
    steps = 5 if quick else total
    for _ in range(1 if quick else 2):
        t0 = time.perf_counter()
        rk4_loop(fd, q0, v0, duration, h, steps)
        generic = min(generic, (time.perf_counter() - t0) * total / steps)
    err = float(np.max(np.abs(traj.q[-1] - Q[-1])))
    return {"duration": duration, "dt": h, "ours": ours, "pin": ref, "generic": generic, "err": err}


def general_chain(n, seed=5):
    """A random standard-DH chain with general twists, offsets and full inertia
    tensors: nothing for the kernels to fold (where the generic path wins batches)."""
    rng = np.random.default_rng(seed)
    links = []
    for i in range(n):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        a, b = rng.uniform(0.02, 0.2, 2)
        links.append(rne.Link(a=rng.uniform(-0.5, 0.5), alpha=rng.uniform(-3, 3), d=rng.uniform(-0.3, 0.3),
                              theta=rng.uniform(-3, 3), mass=rng.uniform(0.5, 5), com=rng.uniform(-0.2, 0.2, 3),
                              inertia=Q @ np.diag([a, b, rng.uniform(abs(a - b), a + b)]) @ Q.T))
    return rne.Model.from_dh(links, name=f"general{n}")


def batch_table(models, pms, quick):
    """Per-state cost against N; inputs of shape (N, n), so N = 1 is a (1, n)
    batch through the checked `Batch` path (a 1-D state takes the fast path)."""
    sizes = [1, 16] if quick else [1, 4, 16, 64, 256, 1024, 4096, 16384]
    out = []
    rng = np.random.default_rng(2)
    names = [x for x in ("ur5", "puma560") if x in models] + ([] if quick else ["general12"])
    for name in names:
        m = models[name] if name in models else general_chain(12)
        for algo, kind in (("rnea", "rnea"), ("forward_dynamics", "fd"), ("mass_matrix", "mass")):
            for N in sizes:
                q, v, a = rng.normal(size=(3, N, m.n))
                if algo == "rnea":
                    fk = lambda: rne.rnea(m, q, v, a, kernel=True)  # noqa: E731
                    fg = lambda: rne.rnea(m, q, v, a, kernel=False)  # noqa: E731
                elif algo == "mass_matrix":
                    fk = lambda: rne.mass_matrix(m, q, kernel=True)  # noqa: E731
                    fg = lambda: rne.mass_matrix(m, q, kernel=False)  # noqa: E731
                else:
                    fk = lambda: rne.forward_dynamics(m, q, v, a, kernel=True)  # noqa: E731
                    fg = lambda: rne.forward_dynamics(m, q, v, a, kernel=False)  # noqa: E731
                number = max(1, 2000 // N) if not quick else 1
                fns = [fk, fg]
                pm = pms.get(name)
                if pm is not None:
                    d = pm.createData()
                    pfn = {"rnea": lambda: [pin.rnea(pm, d, *x) for x in zip(q, v, a)],
                           "mass_matrix": lambda: [pin.crba(pm, d, x) for x in q],
                           "forward_dynamics": lambda: [pin.aba(pm, d, *x) for x in zip(q, v, a)]}[algo]
                    fns.append(pfn)
                t = best(fns, number, 2 if quick else 7)
                out.append({"scene": name, "algo": algo, "N": N, "kernel": t[0] / N, "generic": t[1] / N,
                            "pin": t[2] / N if len(t) > 2 else None,
                            "auto": "kernel" if policy.use_kernel(cache.of(m), None, kind, N) else "generic"})
    return out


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
                  "rnea": T(lambda: r.rne(q, qd, qdd), NUMBER), "forward_dynamics": T(lambda: r.accel(q, qd, qdd), NUMBER),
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
    ours = {"rnea": lambda: rne.rnea(m, q, qd, qdd), "forward_dynamics": lambda: rne.forward_dynamics(m, q, qd, qdd),
            "mass_matrix": lambda: rne.mass_matrix(m, q), "gravity": lambda: rne.gravity_torques(m, q)}
    rows = []
    for algo, fn in ours.items():
        fn()
        (t,) = best([fn], number, repeat)
        rows.append({"algo": algo, "ours": t, "rtb": res[algo]})
    return {"version": res["version"], "rows": rows}


def goals(lat, sim):
    def row(scene, algo):
        return next((r for r in lat if r["scene"] == scene and r["algo"] == algo), None)

    out = []
    for scene, algo, ref, target in (("ur5", "rnea", "pin.rnea", 10), ("ur5", "forward_dynamics", "pin.aba", 10),
                                     ("craig3", "rnea", "pin.rnea", 3), ("planar3", "rnea", "pin.rnea", 3)):
        r = row(scene, algo)
        if r is None or r["pin"] is None:
            continue
        ratio = r["ours"] / r["pin"]
        extra = ""
        if scene in ("craig3", "planar3"):
            extra = f" and {r['ours'] * 1e6:.2f} us <= 5 us: {'yes' if r['ours'] <= 5e-6 else 'no'}"
        out.append((f"{scene} `{algo}` one call", f"{r['ours'] * 1e6:.2f} us", f"{ref} {r['pin'] * 1e6:.2f} us",
                    f"{ratio:.1f}x", f"<= {target}x", ("yes" if ratio <= target else "no") + extra))
    if sim:
        ratio = sim["ours"] / sim["pin"]
        out.append((f"ur5 `simulate` {sim['duration']:g} s RK4 dt = 1 ms", f"{sim['ours'] * 1e3:.1f} ms",
                    f"RK4 loop on pin.aba {sim['pin'] * 1e3:.1f} ms", f"{ratio:.1f}x", "<= 3x",
                    "yes" if ratio <= 3 else "no"))
    return out


def markdown(info, lat, sim, batch, goal_rows, corke=None):
    L = ["# Per-call latency: rne kernels against Pinocchio", ""]
    L += [f"- {line}" for line in info]
    L += ["", "Reproduce: `python benchmarks/bench_latency.py` (add `--quick` for a smoke run).", ""]
    L += ["## Latency goals", "", "| goal | rne | reference | ratio | target | met |", "|---|---|---|---|---|---|"]
    L += ["| " + " | ".join(r) + " |" for r in goal_rows]
    if corke:
        L += ["", f"## Corke's toolbox (roboticstoolbox-python {corke['version']}, its Puma560, run in its own "
              "environment on the same machine, right after) [us]", "",
              "| algorithm | rne puma560 | roboticstoolbox | rtb / rne |", "|---|---|---|---|"]
        names = {"rnea": "rne", "forward_dynamics": "accel", "mass_matrix": "inertia", "gravity": "gravload"}
        for r in corke["rows"]:
            L.append(f"| {r['algo']} vs `{names[r['algo']]}` | {r['ours'] * 1e6:.2f} | {r['rtb'] * 1e6:.2f} "
                     f"| {r['rtb'] / r['ours']:.1f}x |")
    else:
        L += ["", "Corke's roboticstoolbox-python is not installed for this run (see `--rtb-python`): not measured."]
    L += ["", "## One call [us] (float64; minimum over repeats)", "",
          "| scene | n | algorithm | rne (kernel) | rne generic | pinocchio | kernel / pin | generic / kernel | kernel ops |",
          "|---|---|---|---|---|---|---|---|---|"]
    for r in lat:
        p = f"{r['pin'] * 1e6:.2f}" if r["pin"] else "-"
        ratio = f"{r['ours'] / r['pin']:.1f}x" if r["pin"] else "-"
        L.append(f"| {r['scene']} | {r['n']} | {r['algo']} | {r['ours'] * 1e6:.2f} | {r['generic'] * 1e6:.1f} | {p} "
                 f"| {ratio} | {r['generic'] / r['ours']:.0f}x | {r['ops']} |")
    if sim:
        L += ["", "## Simulation", "",
              f"UR5, {sim['duration']:g} s, RK4, dt = {sim['dt'] * 1e3:g} ms, recording every step: "
              f"`rne.simulate` {sim['ours'] * 1e3:.1f} ms, a Python RK4 loop around `pin.aba` "
              f"{sim['pin'] * 1e3:.1f} ms (ratio {sim['ours'] / sim['pin']:.2f}), the generic path "
              f"(`forward_dynamics(kernel=False)` in rne's RK4 step) {sim['generic'] * 1e3:.1f} ms; "
              f"final |q - q_pin| = {sim['err']:.1e}."]
    L += ["", "## Cost per state against batch size [us]", "",
          "Inputs of shape (N, n) through the checked batch path (N = 1 is a (1, n) array; a 1-D state takes "
          "the fast path of the first table); pinocchio: a Python loop over the N states.", "",
          "| scene | algorithm | N | kernel | generic | pinocchio loop | faster of ours | automatic choice |",
          "|---|---|---|---|---|---|---|---|"]
    for r in batch:
        faster = "kernel" if r["kernel"] <= r["generic"] else "generic"
        auto = r["auto"]
        p = f"{r['pin'] * 1e6:.2f}" if r.get("pin") else "-"
        L.append(f"| {r['scene']} | {r['algo']} | {r['N']} | {r['kernel'] * 1e6:.2f} | {r['generic'] * 1e6:.2f} "
                 f"| {p} | {faster} | {auto} |")
    return "\n".join(L) + "\n"


def plot(path, lat, batch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5))
    rows = [r for r in lat if r["pin"]]
    labels = [f"{r['scene']}\n{r['algo'].replace('forward_dynamics', 'fd').replace('mass_matrix', 'M')}" for r in rows]
    x = np.arange(len(rows))
    w = 0.28
    ax1.bar(x - w, [r["generic"] * 1e6 for r in rows], w, label="rne generic")
    ax1.bar(x, [r["ours"] * 1e6 for r in rows], w, label="rne kernel (default)")
    ax1.bar(x + w, [r["pin"] * 1e6 for r in rows], w, label="pinocchio from Python")
    ax1.set_yscale("log")
    ax1.set_xticks(x, labels, fontsize=6, rotation=90)
    ax1.set_ylabel("one call [us]")
    ax1.set_title("Latency of one call")
    ax1.legend(fontsize=8)
    for (scene, algo), style in zip(sorted({(r["scene"], r["algo"]) for r in batch}), ["-", "--", ":", "-.", "-", "--"]):
        rs = [r for r in batch if r["scene"] == scene and r["algo"] == algo]
        N = [r["N"] for r in rs]
        line, = ax2.loglog(N, [r["kernel"] * 1e6 for r in rs], style, marker="o", label=f"{scene} {algo} kernel")
        ax2.loglog(N, [r["generic"] * 1e6 for r in rs], style, marker="x", color=line.get_color(), alpha=0.6,
                   label=f"{scene} {algo} generic")
        if rs[0].get("pin"):
            ax2.loglog(N, [r["pin"] * 1e6 for r in rs], style, marker="", color=line.get_color(), alpha=0.35,
                       linewidth=3, label=f"{scene} {algo} pinocchio loop")
    ax2.set_xlabel("batch size N")
    ax2.set_ylabel("cost per state [us]")
    ax2.set_title("Kernel vs generic batched path")
    ax2.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run in a few seconds")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    ap.add_argument("--rtb-python", default=os.environ.get("RNE_RTB_PYTHON"),
                    help="a Python interpreter with roboticstoolbox-python installed (if not this one)")
    args = ap.parse_args(argv)
    info = machine()
    models, pms = scenes()
    lat = latency_table(models, pms, args.quick)
    sim = simulate_table(models, pms, args.quick)
    batch = batch_table(models, pms, args.quick)
    goal_rows = goals(lat, sim)
    corke = corke_table(args.rtb_python, args.quick)
    if corke:
        info.append(f"roboticstoolbox {corke['version']} (separate environment)")
    md = markdown(info, lat, sim, batch, goal_rows, corke)
    print(md)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "latency.md"), "w") as fh:
        fh.write(md)
    try:
        plot(os.path.join(args.out, "latency.png"), lat, batch)
    except ImportError:
        print("matplotlib not installed: no plot")
    return 0


if __name__ == "__main__":
    sys.exit(main())
