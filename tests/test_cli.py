import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rne
from rne import cli

ROOT = Path(__file__).resolve().parents[1]


def test_demo_prints_states_verdicts_and_plot(tmp_path):
    out = io.StringIO()
    png = tmp_path / "demo.png"
    runs = cli.demo(plot=str(png), out=out, scale=0.04)
    text = out.getvalue()
    assert "craig3 test (a)" in text and "craig3 test (b)" in text and "craig3 test (c)" in text
    assert "(a) at rest" in text and "(b) energy drift of the euler integrator" in text
    assert np.allclose(runs["b"].t[1] - runs["b"].t[0], 0.1)
    pytest.importorskip("matplotlib")
    assert png.stat().st_size > 10_000
    assert f"plot written to {png.resolve()}" in text                   # where it went, as an absolute path


def test_full_demo_verdicts():
    runs = cli.programming_exercise(dt=1e-2, method="rk4")
    lines = cli.verdicts(runs)
    assert lines[0].startswith("(a) at rest")
    assert lines[2].startswith("(c) decays to the hanging rest")


def test_console_help():
    res = subprocess.run([sys.executable, "-m", "rne.cli", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "demo" in res.stdout


def _dalembert_6b(qd, qdd):
    """MATLAB 6B's planar 3R by d'Alembert's principle, written out [N m] (independent of rne)."""
    q = np.radians([10.0, 20.0, 30.0])
    L, m, Izz = (4.0, 3.0, 2.0), (20.0, 15.0, 10.0), (0.5, 0.2, 0.1)
    phi, phid, phidd = np.cumsum(q), np.cumsum(qd), np.cumsum(qdd)
    u = lambda a: np.array([np.cos(a), np.sin(a)])     # noqa: E731
    du = lambda a: np.array([-np.sin(a), np.cos(a)])   # noqa: E731
    joints = [np.zeros(2), L[0] * u(phi[0]), L[0] * u(phi[0]) + L[1] * u(phi[1])]
    tau = np.zeros(3)
    for i in range(3):
        ell = list(L[:i]) + [L[i] / 2]
        p = sum(ell[k] * u(phi[k]) for k in range(i + 1))
        a = sum(ell[k] * (phidd[k] * du(phi[k]) - phid[k] ** 2 * u(phi[k])) for k in range(i + 1))
        f = m[i] * (a - np.array([0.0, -9.81]))
        for j in range(i + 1):
            r = p - joints[j]
            tau[j] += r[0] * f[1] - r[1] * f[0] + Izz[i] * phidd[i]
    return tau


def test_exercise_6b_prints_the_independent_numbers(capsys):
    assert cli.main(["exercise", "6b"]) == 0
    out = capsys.readouterr().out
    tau, G = _dalembert_6b([1.0, 2.0, 3.0], [0.5, 1.0, 1.5]), _dalembert_6b(np.zeros(3), np.zeros(3))
    assert "tau = (" + ", ".join(f"{x:.4f}" for x in tau) + ") N m" in out
    assert "G   = (" + ", ".join(f"{x:.4f}" for x in G) + ") N m" in out


@pytest.mark.parametrize("name, expected", [
    ("6.1", "Izz = m r^2 / 2"),
    ("6.4", "τ_i = ^if_i^T ^iẐ_i"),
    ("6.7", f"16^2 * 24 + 16^3 * 3 = {16**2 * 24 + 16**3 * 3}"),
    ("6.11", "0.0101 kg m^2 at the motor"),
    ("6.12", "θ̇1(0) = b = 0"),
    ("6.18", "it opposes the motion: True; it dissipates: True"),
    ("6a", "with gravity: peak |tau|"),
    ("6C", "final theta"),
])
def test_numeric_exercise_answers(capsys, name, expected):
    assert cli.main(["exercise", name]) == 0
    assert expected in capsys.readouterr().out


@pytest.mark.parametrize("name, expected", [
    ("6.2", "Lagrange's equations give the same: identical"),
    ("6.3", "G1 = 0 (gravity is along joint 1's axis), M12 = M13 = 0"),
    ("6.5", "F1 = v1*θ̇1"),
    ("6.6", "identical to the derived forms"),
    ("6.8", "G2 = c2*g*l2*m2"),
    ("6.9", "M22 = m2 + m3"),
    ("6.10", "Mx11 = m2"),
    ("6.13", "Fx2 = -v1*θ̇1/(c2*l2 + l1)"),
    ("6.14", "Removing the wrong terms found above leaves exactly the true equations: yes"),
    ("6.15", "The recursion's τ1, τ2 equal it term by term."),
    ("6.16", "G2 = -g*l2*m2*s2"),
    ("6.17", "S + Sᵀ = 0: yes"),
    ("6.19", "identical term by term"),
    ("6.20", "Against eq. 6.60 term by term: all equations agree"),
    ("pe", "returns to its initial 10 deg"),
])
def test_symbolic_exercise_answers(capsys, name, expected):
    pytest.importorskip("sympy")
    assert cli.main(["exercise", name]) == 0
    assert expected in capsys.readouterr().out


def test_exercise_list_and_errors(capsys):
    assert cli.main(["exercise", "--list"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()] == [f"6.{k}" for k in range(1, 21)] + ["PE", "6A", "6B", "6C"]
    with pytest.raises(SystemExit) as exc:
        cli.main(["exercise", "6.21"])
    assert exc.value.code == 2 and "unknown exercise '6.21'; known: 6.1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["exercise"])
    assert exc.value.code == 2 and "--list" in capsys.readouterr().err


def test_exercise_without_sympy(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "sympy", None)
    monkeypatch.delitem(sys.modules, "rne.symbolic", raising=False)
    with pytest.raises(SystemExit) as exc:
        cli.main(["exercise", "6.14"])
    err = capsys.readouterr().err
    assert exc.value.code == 1 and "needs sympy: pip install 'rne[symbolic]'" in err and "Traceback" not in err


def test_simulate_writes_csv_and_plot(tmp_path, capsys):
    csv, png = tmp_path / "t.csv", tmp_path / "t.png"
    cli.main(["simulate", "planar3", "--duration", "0.05", "--dt", "0.01", "--q0=-60,90,30",
              "--tau", "20,5,1", "--csv", str(csv), "--plot", str(png)])
    header = csv.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t [s]", "q_q1 [rad]"] and "qd_q1 [rad/s]" in header and header[-1] == "tau_q3 [N m]"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (6, 13)
    np.testing.assert_allclose(np.degrees(data[0, 1]), -60)
    out = capsys.readouterr().out
    assert "final state at t = 0.05 s: q = (" in out and ") deg, qd = (" in out
    pytest.importorskip("matplotlib")
    assert png.stat().st_size > 5000 and f"plot written to {png}" in out


def _readme_6c_line():
    text = (ROOT / "README.md").read_text()
    line = next(x.strip() for x in text.splitlines() if x.strip().startswith("rne simulate planar3"))
    stated = re.search(r"after 4 s theta = \(([-0-9., ]+)\) deg", text).group(1)
    return shlex.split(line.split("#")[0]), [float(v) for v in stated.split(",")]


def test_readme_6c_command_reproduces_6c(tmp_path):
    """The README's line, run as written in a fresh directory, prints MATLAB 6C's final angles."""
    argv, stated = _readme_6c_line()
    assert argv[0] == "rne"
    res = subprocess.run([sys.executable, "-m", "rne.cli", *argv[1:]], cwd=tmp_path, capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    assert res.returncode == 0, res.stderr
    printed = re.search(r"final state at t = 4 s: q = \(([-0-9., ]+)\) deg", res.stdout).group(1)
    printed = [float(v) for v in printed.split(",")]
    assert printed == stated
    # an independent run: DOP853 at tight tolerances on the 6C scene (no gravity)
    model = rne.models.planar3().replace(gravity=(0, 0, 0))
    ref = rne.simulate(model, np.radians([-60, 90, 30]), np.zeros(3), 4.0, torque=[20.0, 5.0, 1.0],
                       method="DOP853", dt=4.0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(printed, np.degrees(ref.q[-1]), atol=0.005)
    assert (tmp_path / "6c.csv").exists()


def test_simulate_gravity_and_lock(tmp_path, capsys):
    csv = str(tmp_path / "x.csv")
    traj = cli.main(["simulate", "planar3", "--gravity", "0", "--duration", "0.01", "--csv", csv, "--plot", ""])
    assert "gravity (0, 0, 0) m/s^2" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--gravity must be gx,gy,gz"):
        cli.main(["simulate", "planar3", "--gravity", "0,9.8", "--csv", csv, "--plot", ""])
    cli.main(["simulate", "planar3", "--lock", "q3=30", "--q0=10,20", "--duration", "0.01", "--csv", csv, "--plot", ""])
    out = capsys.readouterr().out
    assert "2 joints (q1, q2)" in out and "q_q3" not in (tmp_path / "x.csv").read_text()
    cli.main(["simulate", "planar3", "--lock", "2", "--duration", "0.01", "--csv", csv, "--plot", ""])
    assert "2 joints (q1, q2)" in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--lock: joint 'q9' is not in this model"):
        cli.main(["simulate", "planar3", "--lock", "q9", "--csv", csv, "--plot", ""])
    assert traj == 0


def test_simulate_reports_the_step_taken(tmp_path, capsys):
    cli.main(["simulate", "planar3", "--duration", "1", "--dt", "0.3", "--csv", str(tmp_path / "x.csv"), "--plot", ""])
    assert "dt = 0.25 s (1 s in 4 equal steps; --dt 0.3 is the largest step)" in capsys.readouterr().out


def test_simulate_unwritable_outputs_are_clear_errors(tmp_path):
    for option in ("--csv", "--plot"):
        args = ["simulate", "planar3", "--csv", str(tmp_path / "x.csv"), "--plot", str(tmp_path / "x.png")]
        args[args.index(option) + 1] = "/nonexistent/x.out"
        res = subprocess.run([sys.executable, "-m", "rne.cli", *args], capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert res.returncode != 0 and "Traceback" not in res.stderr
        assert f"cannot write {option} /nonexistent/x.out" in res.stderr


def test_simulate_help_names_the_units():
    res = subprocess.run([sys.executable, "-m", "rne.cli", "simulate", "--help"], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    text = " ".join(res.stdout.split())
    assert "in DEGREES" in text and "in rad/s" in text and "angles in rad" in text and "--gravity" in text


def test_simulate_bad_arguments(tmp_path):
    with pytest.raises(SystemExit):
        cli.main(["simulate", "planar3", "--q0", "1,2", "--csv", str(tmp_path / "x.csv"), "--plot", ""])
    with pytest.raises(SystemExit):
        cli.main(["simulate", "planar3", "--dt", "-1", "--csv", str(tmp_path / "x.csv"), "--plot", ""])
