"""Generated code: each model's computations as straight-line programs.

* `trace` -- run an algorithm of `rne.algorithms` on symbols, keep a graph;
* `emit` -- write a graph out for a target (Python floats, NumPy rows, numba);
* `ops` -- the operations of a graph, one row each with every target's way of writing it;
* `kernels` -- one kind of one model, traced, emitted and compiled;
* `cache` -- the kernels of each model, kept apart from the model;
* `policy` -- which path a call takes.

A simulation evaluates the dynamics one state at a time, and on tiny arrays
every NumPy operation costs about a microsecond whatever its size; the
kernels take the other road: the model's constants folded in once, every
zero twist, zero centre-of-mass coordinate, point mass, missing friction,
``qd = 0`` (gravity load) and ``qdd = 0`` (bias torques) removed, and the
surviving arithmetic written out once per target.
"""
