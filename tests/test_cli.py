import io
import os
import re
import shlex
import subprocess
import sys
import warnings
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


def _docs_6c_line():
    text = (ROOT / "docs" / "guide" / "command-line.md").read_text()
    line = next(x[2:] for x in text.splitlines() if x.startswith("$ rne simulate planar3"))
    stated = re.search(r"after 4 s theta = \(([-0-9., ]+)\) deg", text).group(1)
    return shlex.split(line.split("#")[0]), [float(v) for v in stated.split(",")]


def test_docs_6c_command_reproduces_6c(tmp_path):
    """The command-line page's line, run as written in a fresh directory, prints MATLAB 6C's final angles."""
    argv, stated = _docs_6c_line()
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


def _cli(*args, cwd=None, **kw):
    return subprocess.run([sys.executable, "-m", "rne", *args], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}, timeout=300, **kw)


def test_version_and_python_m_rne():
    res = _cli("--version")
    assert res.returncode == 0 and res.stdout == f"rne {rne.__version__}\n" and res.stderr == ""
    from rne._version import __version__

    assert rne.__version__ == __version__ and __version__.count(".") == 2
    res = _cli("exercise", "6b")                                  # python -m rne runs the command line
    assert res.returncode == 0 and res.stdout.startswith("MATLAB 6B")


@pytest.mark.parametrize("args", [["exercise", "--list"], ["exercise", "6b"], ["--help"], ["--version"],
                                  ["simulate", "planar3", "--duration", "0.01", "--plot", "", "--csv", "x.csv"]])
def test_closed_stdout_exits_quietly_with_141(args, tmp_path):
    """A reader that closes the pipe before reading: no traceback, exit status 141 (128 + SIGPIPE).

    argparse itself writes the help and version texts and drops them quietly when the pipe is closed: 0.
    """
    proc = subprocess.Popen([sys.executable, "-m", "rne", *args], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)})
    proc.stdout.close()                                            # closed before the command writes
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == (0 if args[0].startswith("--") else cli.PIPE_CLOSED) and cli.PIPE_CLOSED == 141
    assert err == ""


def test_head_one_reads_the_first_line(tmp_path):
    """``rne exercise --list | head -1``: the first line, and 0 or 141 (the pipe closed early), no traceback."""
    proc = subprocess.Popen([sys.executable, "-m", "rne", "exercise", "--list"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(ROOT)})
    first = proc.stdout.readline().decode()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) in (0, 141) and err == ""
    assert first.startswith("6.1 ")


def test_simulate_with_coulomb_friction_defaults_to_stick_slip(tmp_path, capsys):
    csv = str(tmp_path / "x.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cli.main(["simulate", "puma560", "--duration", "0.05", "--csv", csv, "--plot", ""])
    out, err = capsys.readouterr()
    assert "0.05 s with stick_slip (event-driven; the default for Coulomb friction)" in out and err == ""
    cli.main(["simulate", "planar3", "--duration", "0.01", "--csv", csv, "--plot", ""])   # no friction: rk4
    assert "with rk4, dt = 0.001 s" in capsys.readouterr().out


def test_simulate_warnings_are_one_line_each(tmp_path):
    """An explicit rk4 on Coulomb friction warns in one line, without a line of Python source."""
    res = _cli("simulate", "Puma560", "--method", "RK4", "--duration", "0.01", "--plot", "", "--csv", "x.csv",
               cwd=tmp_path)
    assert res.returncode == 0 and "with rk4, dt = 0.001 s" in res.stdout
    assert res.stderr.splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith("rne simulate: CoulombWarning: the fixed-step method 'rk4'")
    assert ".py" not in res.stderr and "warn(" not in res.stderr


def test_simulate_names_and_methods_in_any_case(tmp_path, capsys):
    csv = str(tmp_path / "x.csv")
    cli.main(["simulate", "PLANAR3", "--method", "Midpoint", "--duration", "0.01", "--csv", csv, "--plot", ""])
    assert "planar3: 3 joints" in capsys.readouterr().out
    with pytest.raises(SystemExit, match=r"unknown scene 'planar4'; did you mean 'planar3'"):
        cli.main(["simulate", "planar4", "--csv", csv, "--plot", ""])
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "planar3", "--method", "rk5", "--csv", csv, "--plot", ""])
    assert exc.value.code == 2 and "did you mean 'RK45' or 'rk4'?" in capsys.readouterr().err


def test_simulate_initial_state_units(tmp_path):
    """--q0 is --q0-deg and --qd0 is --qd0-rad; --q0-rad and --qd0-deg give the same run."""
    def run(*flags):
        csv = tmp_path / "x.csv"
        cli.main(["simulate", "planar3", "--duration", "0.02", "--dt", "0.01", *flags, "--csv", str(csv),
                  "--plot", ""])
        return np.loadtxt(csv, delimiter=",", skiprows=1)

    deg = run("--q0=-60,90,30", "--qd0", "1,0,-0.5")
    q = ",".join(repr(float(x)) for x in np.radians([-60, 90, 30]))
    qd = ",".join(repr(float(x)) for x in np.degrees([1, 0, -0.5]))
    np.testing.assert_allclose(run("--q0-deg=-60,90,30", "--qd0-rad", "1,0,-0.5"), deg, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(run(f"--q0-rad={q}", f"--qd0-deg={qd}"), deg, rtol=1e-9, atol=1e-12)
    with pytest.raises(SystemExit):                                 # one unit per quantity
        run("--q0", "1,2,3", "--q0-rad", "1,2,3")


def _option_help(text, flag):
    """The help text of one option in ``--help`` output (its lines up to the next option)."""
    lines = text.split("\n")
    start = next(i for i, line in enumerate(lines) if re.match(rf"\s+{re.escape(flag)}\b", line))
    block = [lines[start]]
    for line in lines[start + 1:]:
        if re.match(r"\s{1,4}-", line) or not line.strip():
            break
        block.append(line)
    return " ".join(" ".join(block).split())


def test_simulate_help_states_every_numeric_unit():
    text = _cli("simulate", "--help").stdout
    for flag, unit in [("--duration", "[s]"), ("--dt", "[s]"), ("--every", "[s]"), ("--gravity", "[m/s^2]"),
                       ("--lock", "[deg, or m for prismatic"), ("--q0 Q0, --q0-deg", "in DEGREES (m for prismatic"),
                       ("--q0-rad", "in radians (m for prismatic)"), ("--qd0 QD0, --qd0-rad", "in rad/s (m/s"),
                       ("--qd0-deg", "in deg/s (m/s"), ("--tau", "[N m, or N for prismatic")]:
        assert unit in _option_help(text, flag), (flag, _option_help(text, flag))
    assert "current folder" in _option_help(text, "--csv") and "current folder" in _option_help(text, "--plot")


def test_every_file_written_is_reported_with_its_path(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    cli.main(["simulate", "planar3", "--duration", "0.01"])          # the default outputs, in the current folder
    out = capsys.readouterr().out
    assert f"11 samples written to {tmp_path / 'trajectory.csv'} (" in out
    pytest.importorskip("matplotlib")
    assert f"plot written to {tmp_path / 'trajectory.png'}" in out and (tmp_path / "trajectory.png").exists()
