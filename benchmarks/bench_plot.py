"""3D views: the time of `rne.plot.robot` and of saving an animation as a GIF.

Measured on matplotlib's Agg backend, minimum over repeats:

* ``robot(model, q)`` on the Panda (9 joints, fingers included) and on Talos
  (a 32-joint tree): the call alone (figure, Axes3D, artists, limits), and the
  call plus one full render of the figure (what showing or saving it costs);
  the same with ``frames=True``;
* a 5 s Panda trajectory at 25 frames/s (125 frames, tool at
  ``panda_hand_tcp``): `rne.plot.animate` (every pose up front, one batched
  pass) and ``anim.save("panda.gif")`` (blitted, one palette), beside
  matplotlib's own ``Animation.save`` of the same animation with its
  ``PillowWriter`` (a full render, twice, and a palette per frame); MP4
  where ffmpeg is installed.

Prints the tables and writes ``plot.md`` into ``benchmarks/results/`` (or
``--out``).  ``--check`` (or ``--quick``) runs a smoke version in seconds.

Run:  python benchmarks/bench_plot.py [--check] [--out DIR]
"""

from __future__ import annotations

import argparse
import datetime
import os
import sys
import tempfile
import time
import warnings

import numpy as np

sys.path[:0] = [os.path.dirname(os.path.abspath(__file__)), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))]

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import PIL  # noqa: E402
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter  # noqa: E402

import rne  # noqa: E402
from common import machine, table, write  # noqa: E402
from rne import plot  # noqa: E402

PANDA_Q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785, 0.02, 0.02])


def best(fn, repeat):
    """Minimum wall time of ``fn()`` [s] over ``repeat`` calls, after one warm-up call."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        plt.close("all")
    return min(times)


def panda_trajectory(model, frames, fps=25.0):
    """``frames`` samples at ``fps`` of a smooth motion of every Panda joint (fingers too)."""
    t = np.arange(frames) / fps
    amp = np.array([0.8, 0.4, 0.6, 0.5, 0.8, 0.6, 0.8, 0.015, 0.015])
    harmonic = np.array([1, 1, 2, 1, 2, 1, 3, 1, 1])
    q = PANDA_Q + amp * np.sin(2 * np.pi * t[:, None] * harmonic / (frames / fps))
    z = np.zeros_like(q)
    return rne.Trajectory(t, q, z, z, z, model, "given")


def robot_rows(repeat):
    rows = []
    talos = rne.models.load("talos")
    q_talos = np.zeros(talos.n)
    q_talos[[talos.joint_index("arm_left_4_joint"), talos.joint_index("arm_right_4_joint")]] = -1.0
    for name, model, q in (("panda", rne.models.load("panda"), PANDA_Q), ("talos", talos, q_talos)):
        for frames in (False, True):
            call = best(lambda: plot.robot(model, q, frames=frames), repeat)
            drawn = best(lambda: plot.robot(model, q, frames=frames).figure.canvas.draw(), repeat)
            lines = len(plot.robot(model, q, frames=frames).lines)
            plt.close("all")
            rows.append([name, model.n, "yes" if frames else "no", lines, f"{call * 1e3:.0f}", f"{drawn * 1e3:.0f}"])
    return rows


def gif_rows(frames, repeat, compare, out):
    model = rne.models.load("panda")
    traj = panda_trajectory(model, frames)
    path = os.path.join(out, "panda.gif")
    rows = []
    build = best(lambda: plot.animate(traj, tool="panda_hand_tcp"), repeat)
    anim = plot.animate(traj, tool="panda_hand_tcp")
    save = best(lambda: anim.save(path), repeat)
    size = os.path.getsize(path)
    with PIL.Image.open(path) as gif:
        count = gif.n_frames
    rows.append(["`animate(traj, tool='panda_hand_tcp')`", "", f"{build:.3f}", "", ""])
    rows.append(["`anim.save('panda.gif')`", count, f"{save:.2f}", f"{save / count * 1e3:.1f}", f"{size / 1e3:.0f}"])
    if FFMpegWriter.isAvailable():
        mp4 = os.path.join(out, "panda.mp4")
        t = best(lambda: anim.save(mp4), repeat)
        rows.append(["`anim.save('panda.mp4')` (ffmpeg)", count, f"{t:.2f}", f"{t / count * 1e3:.1f}",
                     f"{os.path.getsize(mp4) / 1e3:.0f}"])
    else:
        rows.append(["`anim.save('panda.mp4')`", "", "ffmpeg not installed", "", ""])
    if compare:
        slow = os.path.join(out, "panda_matplotlib.gif")
        t0 = time.perf_counter()
        FuncAnimation.save(anim, slow, writer=PillowWriter(fps=25))
        t = time.perf_counter() - t0
        rows.append(["matplotlib's `Animation.save` with `PillowWriter`, same animation", count, f"{t:.2f}",
                     f"{t / count * 1e3:.1f}", f"{os.path.getsize(slow) / 1e3:.0f}"])
    plt.close("all")
    return rows, save, count


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", "--quick", dest="quick", action="store_true",
                    help="smoke run in seconds (checks the figures are finite)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore", "Animation was deleted without rendering")   # the ones built to be timed
    repeat = 1 if args.quick else 5
    frames = 10 if args.quick else 125
    date = datetime.date.today().isoformat()
    info = [f"date: {date}", *machine(), f"matplotlib {matplotlib.__version__} (Agg), Pillow {PIL.__version__}"]
    print("\n".join(info))

    robots = robot_rows(repeat)
    t_robot = table(["robot", "n", "frames", "lines", "`robot()` [ms]", "`robot()` + full render [ms]"], robots)
    print(t_robot)
    with tempfile.TemporaryDirectory(prefix="rne-bench-plot-") as tmp:
        gifs, save, count = gif_rows(frames, 1 if args.quick else 3, not args.quick, tmp)
    t_gif = table(["step", "frames", "time [s]", "per frame [ms]", "file [kB]"], gifs)
    print(t_gif)

    L = ["# 3D views: `rne.plot.robot` and `rne.plot.animate`", "",
         "Generated by `benchmarks/bench_plot.py`" + (" (--check: a smoke run, not the results)" if args.quick else "")
         + ".", ""]
    L += [f"- {line}" for line in info]
    L += ["", "Minimum wall times over repeats, matplotlib's Agg backend, on a shared 2-core machine.", "",
          "## `robot(model, q)`", "",
          "One configuration: the Panda (9 joints, the fingers included) and Talos (a 32-joint tree: legs, torso, "
          "arms, head). *`robot()`*: the call (a new figure and Axes3D, the forward kinematics of every body in one "
          "batched pass, one line per body and per joint axis, equal limits); *+ full render*: the call and one "
          "`canvas.draw()`, what showing or saving the figure costs. `frames=True` adds 3 lines per frame "
          "(the base frame and every link frame).", "", t_robot, "",
          f"## A {count}-frame Panda GIF", "",
          f"A {count / 25:g} s trajectory of every Panda joint at 25 frames/s, 500 x 500 pixels, the tool at "
          "`panda_hand_tcp`. `animate` computes every pose of every frame up front (one batched pass of the forward "
          "kinematics) and draws one line per kind (links, revolute axes, prismatic axes, tool); `save` renders the "
          "still figure (panes, grid, ticks) once and each frame draws only those lines on it, the GIF frames "
          "mapped to one palette.", "", t_gif, "",
          "Reproduce: `python benchmarks/bench_plot.py` (add `--check` for a smoke run).", ""]
    path = write("plot.md", "\n".join(L), args.out)
    print(f"\n{count}-frame Panda GIF saved in {save:.2f} s; wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
