"""Telling the user about long work: progress of a simulation, its caps, and compile notices.

* `Progress` -- a progress display over simulated time: a tqdm bar when tqdm
  is installed, else a plain line on stderr at every tenth of the run;
* `Pace` -- the spans of steps a fixed-step run is cut into when it is
  watched (a progress display or a wall-time cap), sized to about a fifth of
  a second each, so that the compiled loop reports between two compiled calls;
* `Watch` -- the same for scipy's adaptive methods: a terminal event that
  `solve_ivp` calls once per step, which updates the display and ends the run
  at ``max_steps`` steps or ``max_seconds`` seconds;
* `LimitError` -- what a run that hit its cap raises: the time reached and the
  trajectory so far;
* `notice` / `report` -- one line on the ``"rne"`` logger before a compile
  expected to take more than `NOTICE_SECONDS`, and after it with the time it
  took.

The logger is Python's `logging` logger ``"rne"``; its messages are at INFO
(DEBUG for the short compiles) and, like every library logger, silent until
the application configures logging::

    import logging
    logging.basicConfig(level=logging.INFO)      # or: logging.getLogger("rne").setLevel(logging.INFO)
"""

from __future__ import annotations

import logging
import math
import sys
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = ["Progress", "Pace", "Watch", "LimitError", "limit_error", "notice", "report", "logger", "NOTICE_SECONDS"]

#: The package's logger: compile notices (INFO), short compiles (DEBUG).
logger = logging.getLogger("rne")

#: A compile expected to take at least this long [s] is announced at INFO.
NOTICE_SECONDS = 1.0


def _where(cached):
    if not cached:
        return "kept in memory for this process"
    from ..codegen.diskcache import cache_dir

    path = cache_dir()
    return f"cached in {path}" if path is not None else "compiled in memory (the disk cache is not usable)"


def notice(what, label, estimate, cached=True):
    """Say once, before it starts, that compiling ``what`` for the model ``label`` takes about ``estimate`` s.

    Only compiles expected to take at least `NOTICE_SECONDS` are announced
    (at INFO on the ``"rne"`` logger), with where the machine code is kept:
    the disk cache, or (``cached`` False: a user's callback) this process.
    """
    if estimate >= NOTICE_SECONDS:
        logger.info("rne: compiling %s for %s: about %.1f s, once; %s", what, label, estimate, _where(cached))


def report(what, label, seconds, cached=True):
    """Log the time compiling (or loading) ``what`` took: INFO from `NOTICE_SECONDS` on, else DEBUG."""
    logger.log(logging.INFO if seconds >= NOTICE_SECONDS else logging.DEBUG,
               "rne: %s for %s ready in %.2f s; %s", what, label, seconds, _where(cached))


class LimitError(RuntimeError):
    """A simulation ended at its cap (``max_steps`` or ``max_seconds`` of `rne.simulate`).

    Attributes
    ----------
    t : float
        The simulated time reached [s].
    limit : str
        ``'max_steps'`` or ``'max_seconds'``.
    trajectory : rne.Trajectory or None
        The motion up to ``t`` (its samples so far), when there is one.
    """

    def __init__(self, message: str, t: float, limit: str, trajectory: Trajectory | None = None) -> None:
        super().__init__(message)
        self.t, self.limit, self.trajectory = float(t), limit, trajectory


def _tqdm():
    """tqdm's bar class, or None when tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm


class Progress:
    """A progress display over simulated time ``[0, duration]``.

    Parameters
    ----------
    label : str
        What runs (shown before the bar).
    duration : float
        Simulated time of the run [s].
    enabled : bool
        False: a display that shows nothing (every method a no-op).
    stream : file, optional
        Where to write; default ``sys.stderr``.

    Notes
    -----
    With tqdm installed the display is a tqdm bar counting simulated seconds;
    without, a plain line ``label: 40% (t = 0.4 of 1 s, 0.8 s)`` on the
    stream at every tenth of the run and one at the end.
    """

    def __init__(self, label, duration, enabled=True, stream=None):
        self.label, self.duration, self.enabled = label, float(duration), bool(enabled)
        self.stream = stream if stream is not None else sys.stderr
        self.t, self.bar, self.shown, self.closed, self.started = 0.0, None, -1, False, False
        self.start = time.perf_counter()

    def begin(self):
        """Show the display (at t = 0); the first update does it too.  Its clock starts here, after any compile."""
        if not self.enabled or self.started:
            return
        self.started, self.start = True, time.perf_counter()
        tqdm = _tqdm()
        if tqdm is not None:
            self.bar = tqdm(total=self.duration, desc=self.label, unit="s", file=self.stream, leave=True,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g} of {total:.4g} s "
                                       "[{elapsed}<{remaining}]")
        else:
            self._line(0.0)

    def _line(self, t):
        tenth = int(10 * t / self.duration + 1e-9) if self.duration > 0 else 10
        if tenth > self.shown:
            self.shown = tenth
            print(f"{self.label}: {10 * tenth:3d}% (t = {t:.4g} of {self.duration:.4g} s, "
                  f"{time.perf_counter() - self.start:.1f} s)", file=self.stream, flush=True)

    def __call__(self, t):
        """Move the display to simulated time ``t`` [s] (never backwards)."""
        if not self.enabled or self.closed or not t > self.t:
            return
        self.begin()
        t = min(float(t), self.duration)
        if self.bar is not None:
            self.bar.update(t - self.t)
        else:
            self._line(t)
        self.t = t

    def close(self, t=None):
        """End the display at simulated time ``t`` (default where it is)."""
        if not self.enabled or self.closed:
            return
        self.begin()
        if t is not None:
            self(t)
        if self.bar is not None:
            self.bar.close()
        elif self.t < self.duration:
            print(f"{self.label}: stopped at t = {self.t:.4g} of {self.duration:.4g} s "
                  f"({time.perf_counter() - self.start:.1f} s)", file=self.stream, flush=True)
        self.closed = True


class Pace:
    """The spans of steps of a fixed-step run: one span, or short ones when the run is watched.

    Parameters
    ----------
    steps : int
        Steps of the run.
    h : float
        The step [s].
    progress : Progress
    max_seconds : float or None
        Wall-time cap [s].
    target : float
        Wall time per span [s] while watched.

    Iterating gives ``(first, last)`` step ranges; between two spans the
    display moves and the cap is checked (`stopped` is then True and
    iteration ends).  Unwatched, the one span ``(0, steps)``.
    """

    def __init__(self, steps, h, progress, max_seconds=None, target=0.2):
        self.steps, self.h, self.progress, self.max_seconds, self.target = steps, h, progress, max_seconds, target
        self.stopped, self.reached = False, 0
        self.start = time.perf_counter()

    @property
    def watched(self):
        return self.progress.enabled or self.max_seconds is not None

    def __iter__(self):
        if not self.watched:
            yield 0, self.steps
            self.reached = self.steps
            return
        first, size = 0, max(1, min(self.steps // 200, 1000))
        self.progress.begin()
        while first < self.steps:
            last = min(self.steps, first + size)
            began = time.perf_counter()
            yield first, last
            self.reached = first = last
            self.progress(last * self.h)
            spent = time.perf_counter() - began
            size = max(1, min(int(size * self.target / max(spent, 1e-4)), 10 * size))
            if (self.max_seconds is not None and first < self.steps
                    and time.perf_counter() - self.start > self.max_seconds):
                self.stopped = True
                return


class Watch:
    """A terminal event for `scipy.integrate.solve_ivp`: progress, and the ``max_steps`` / ``max_seconds`` caps.

    `solve_ivp` calls an event once at the start and once after every step;
    the watch counts the steps, moves the display, and when a cap is reached
    at the end of step ``k`` (time ``t_k``) it becomes ``t_k - t``, which is
    zero there: the integration ends at ``t_k`` with everything up to it.
    ``begin()`` starts a new `solve_ivp` call (the event-driven method makes
    several).
    """

    terminal = True
    direction = 0

    def __init__(self, progress, max_steps=None, max_seconds=None):
        self.progress, self.max_steps, self.max_seconds = progress, max_steps, max_seconds
        self.steps, self.stop, self.limit, self.last_step = 0, None, None, math.nan
        self.start, self._first, self._t = time.perf_counter(), True, None

    def begin(self):
        self._first = True

    def __call__(self, t, y):
        if self.stop is not None:
            return self.stop - t
        if self._first:                                  # the start of a solve_ivp call, not a step
            self._first, self._t = False, t
            return 1.0
        self.steps += 1
        self.last_step, self._t = t - self._t, t
        self.progress(t)
        if self.max_steps is not None and self.steps >= self.max_steps:
            self.limit = "max_steps"
        elif self.max_seconds is not None and time.perf_counter() - self.start > self.max_seconds:
            self.limit = "max_seconds"
        else:
            return 1.0
        self.stop = t
        return 0.0


def limit_error(method, watch, duration, trajectory=None):
    """The `LimitError` of an adaptive or event-driven run that ``watch`` stopped at its cap.

    ``duration`` [s] is the run's; ``trajectory`` the motion so far.
    """
    t = watch.stop
    if watch.limit == "max_steps":
        why = (f"after max_steps = {watch.max_steps} steps (the last {watch.last_step:.3g} s long): raise "
               "max_steps or loosen rtol / atol" + ("" if method in ("Radau", "BDF", "LSODA") else
                                                    "; for a stiff arm (high gains, stiff friction) use 'Radau' "
                                                    "or 'BDF'"))
    else:
        why = (f"after max_seconds = {watch.max_seconds:g} s of wall time ({watch.steps} steps): raise "
               "max_seconds, loosen rtol / atol, or use a fixed-step method")
    return LimitError(f"{method} stopped at t = {t:.6g} s of {duration:g} s {why}", t, watch.limit, trajectory)

