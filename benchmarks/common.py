"""Shared pieces of the benchmark scripts: machine description, timing, tables."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results"


def machine():
    """One line each: CPU, cores, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    lines = [f"CPU: {cpu}, {os.cpu_count()} cores; {platform.system()} {platform.release()}",
             f"Python {platform.python_version()}, numpy {np.__version__}"]
    versions = []
    for mod in ("scipy", "pinocchio", "roboticstoolbox"):
        try:
            versions.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            versions.append(f"{mod} not installed")
    import rne

    versions.append(f"rne {rne.__version__}")
    lines.append(", ".join(versions))
    env = {k: os.environ[k] for k in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE", "OMP_NUM_THREADS") if k in os.environ}
    if env:
        lines.append("environment: " + ", ".join(f"{k}={v}" for k, v in env.items()))
    return lines


def best_time(fn, repeat=5, number=1, budget=None):
    """Best wall time of one call [s] over ``repeat`` rounds of ``number`` calls."""
    fn()  # warm up (caches, generated kernels)
    best = np.inf
    start = time.perf_counter()
    for _ in range(repeat):
        t = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t) / number)
        if budget is not None and time.perf_counter() - start > budget:
            break
    return best


def table(header, rows):
    """A Markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def us(seconds):
    return f"{seconds * 1e6:.3g}"


def write(name, text, out_dir=None):
    out_dir = Path(out_dir or RESULTS)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / name
    path.write_text(text)
    return path


def pinocchio_model(name, lock=None):
    """The example-robot-data robot ``name`` as (rne Model, pinocchio Model), same joints."""
    import warnings

    import pinocchio as pin

    import rne
    from rne.models import robots

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pm = pin.buildModelFromUrdf(str(robots.urdf_path(name)))
        model = rne.Model.from_pinocchio(pm)
    if lock:
        ids = [pm.getJointId(j) for j in lock]
        pm = pin.buildReducedModel(pm, ids, pin.neutral(pm))
        model = model.reduced(lock={j: 0.0 for j in lock})
    return model, pm
