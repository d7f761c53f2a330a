"""How far symbolic derivation scales: derive, simplify, lambdify, check against rnea.

Run:  python benchmarks/bench_symbolic.py [--full]

Prints one row per arm: joints, method, simplify, seconds to derive, seconds to
lambdify, size of tau (sympy count_ops) and the largest difference from
`rne.rnea` at 100 random states.  ``--full`` also tries the Puma 560 with
simplification (slow).
"""

import sys
from pathlib import Path
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout's rne

import rne
from rne import symbolic
from rne.models.puma560 import _ROWS


def puma_links(n=6):
    links = []
    for d, a, al, m, r, Ixx, Iyy, Izz, Jm, G, B, tcp, tcn, _ in _ROWS[:n]:
        links.append(rne.Link(d=d, a=a, alpha=al, mass=m, com=r, inertia=np.diag([Ixx, Iyy, Izz]),
                              armature=Jm, gear_ratio=G, viscous=B * G**2,
                              coulomb=(abs(G) * tcp, abs(G) * abs(tcn))))
    return links


def craig3_links():
    return [rne.Link(mass=4.6, com=(0.5, 0, 0)), rne.Link(a=0.5, mass=2.3, com=(0.5, 0, 0)),
            rne.Link(a=0.5, mass=1.0, inertia=np.diag([0.05, 0.1, 0.1]))]


def row(name, links, conv, grav, method, simplify, model):
    t = time.perf_counter()
    dyn = symbolic.derive(links, convention=conv, gravity=grav, method=method, simplify=simplify)
    t_derive = time.perf_counter() - t
    t = time.perf_counter()
    f = dyn.lambdify()
    t_lamb = time.perf_counter() - t
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.normal(size=(3, 100, dyn.n))
    t = time.perf_counter()
    tau = f(q, qd, qdd)
    t_eval = (time.perf_counter() - t) / 100
    err = np.max(np.abs(tau - rne.rnea(model, q, qd, qdd)))
    size = sum(int(symbolic.sp.count_ops(e)) for e in dyn.tau)
    print(f"{name:10s} {dyn.n:2d} {method:13s} {str(simplify):5s} {t_derive:8.2f} {t_lamb:8.2f} "
          f"{t_eval * 1e6:8.1f} {size:8d} {err:9.1e}", flush=True)


def main(full=False):
    print(f"{'arm':10s} {'n':>2s} {'method':13s} {'simpl':5s} {'derive s':>8s} {'lambd s':>8s} "
          f"{'us/state':>8s} {'ops':>8s} {'max err':>9s}")
    g = (0.0, -9.8, 0.0)
    m3 = rne.Model.from_mdh(craig3_links(), gravity=g)
    for method in ("newton_euler", "lagrange"):
        row("craig3", craig3_links(), "mdh", g, method, True, m3)
    for n in (3, 4, 5, 6):
        model = rne.Model.from_dh(puma_links(n), gravity=(0, 0, -9.81), check_inertia=False)
        row(f"puma[:{n}]", puma_links(n), "dh", (0, 0, -9.81), "newton_euler", False, model)
        if n == 3:
            row(f"puma[:{n}]", puma_links(n), "dh", (0, 0, -9.81), "newton_euler", True, model)
    if full:
        model = rne.models.puma560()
        row("puma560", puma_links(), "dh", (0, 0, -9.81), "newton_euler", True, model)


if __name__ == "__main__":
    main("--full" in sys.argv)
