import io
import subprocess
import sys

import numpy as np
import pytest

from rne import cli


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


def test_full_demo_verdicts():
    runs = cli.programming_exercise(dt=1e-2, method="rk4")
    lines = cli.verdicts(runs)
    assert lines[0].startswith("(a) at rest")
    assert lines[2].startswith("(c) decays to the hanging rest")


def test_console_help():
    res = subprocess.run([sys.executable, "-m", "rne.cli", "--help"], capture_output=True, text=True)
    assert res.returncode == 0 and "demo" in res.stdout


@pytest.mark.parametrize("name, expected", [
    ("6B", "tau = (853.6032, 637.2026, 296.8187) N m"),
    ("6.7", "3 * 16^9"),
    ("6.11", "0.0101 kg m^2 at the motor"),
    ("6.1", "Izz = m r^2 / 2"),
])
def test_exercise_answers(capsys, name, expected):
    assert cli.main(["exercise", name]) == 0
    assert expected in capsys.readouterr().out


def test_simulate_writes_csv_and_plot(tmp_path, capsys):
    csv, png = tmp_path / "t.csv", tmp_path / "t.png"
    cli.main(["simulate", "planar3", "--duration", "0.05", "--dt", "0.01", "--q0=-60,90,30",
              "--tau", "20,5,1", "--csv", str(csv), "--plot", str(png)])
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(data) == 6 and "q_q1" in data.dtype.names
    np.testing.assert_allclose(np.degrees(data["q_q1"][0]), -60)
    pytest.importorskip("matplotlib")
    assert png.stat().st_size > 5000


def test_simulate_bad_arguments(tmp_path):
    with pytest.raises(SystemExit):
        cli.main(["simulate", "planar3", "--q0", "1,2", "--csv", str(tmp_path / "x.csv"), "--plot", ""])
    with pytest.raises(SystemExit):
        cli.main(["simulate", "planar3", "--dt", "-1", "--csv", str(tmp_path / "x.csv"), "--plot", ""])
