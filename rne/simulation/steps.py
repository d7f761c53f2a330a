"""The explicit step of one model and method as generated code.

`rne.simulation.methods.step` is traced (`rne.codegen.trace`) with the arm's
dynamics as an opaque call of the model's forward-dynamics kernel, the
applied torque as an input (constant) or as a call of the torque function
(callback), and the friction power traced in.  The graph is emitted for the
target at hand (`rne.codegen.emit`): Python floats (one arm), NumPy rows (a
batch), numba (the compiled tier).  So the one step of `methods` is the step
of every path, written out per model with no interpretation left.

The emitted function is ``step(t, h, x, u, torque) -> (x', qdd, tau)``
(Python targets) or ``step(t, h, x, u, torque, out) -> bool`` (numba), with
``x = (q, qd, w)`` the flat state, ``u`` the constant torque and ``torque``
the callback (`TORQUE` modes).
"""

from __future__ import annotations

from ..algorithms.rnea import friction
from ..codegen.emit import TARGETS, emit
from ..codegen.trace import Graph
from . import methods

__all__ = ["trace_step", "step_source", "CONSTANT", "CALLBACK"]

#: Torque modes: a constant input ``u``, or a call of ``torque(t, q, qd)``.
CONSTANT, CALLBACK = "constant", "callback"


def trace_step(constants, method, mode):
    """Trace one step of ``method`` on a model.

    Parameters
    ----------
    constants : rne.model.Constants
    method : str
        A key of `rne.simulation.methods.TAYLOR` or `TABLEAUS`.
    mode : {'constant', 'callback'}

    Returns
    -------
    graph : Graph
    outputs : list
        ``x'`` (``2 n + 2``), then ``qdd`` and ``tau`` at the start of the step.
    """
    n = constants.n
    rule = methods.TAYLOR.get(method) or methods.TABLEAUS[method]
    g = Graph()
    t, h = g.input("t", 1)[0], g.input("h", 1)[0]
    x = g.input("x", 2 * n + 2)
    u = g.input("u", n)

    def rate(ts, y):
        q, qd = y[:n], y[n:2 * n]
        tau = u if mode == CONSTANT else g.invoke("torque", [[ts], q, qd], n, "function")
        acc = g.invoke("fd", [q, qd, tau], n, "kernel")
        p_tau = sum(v * f for v, f in zip(qd, tau))
        p_f = sum(v * f for v, f in zip(qd, friction(constants, qd, g.numbers))) if constants.has_friction else 0.0
        return [*qd, *acc, p_tau, p_f], (acc, tau)

    new, (acc, tau) = methods.step(rule, rate, t, x, h, n)
    return g, [*new, *acc, *tau]


def step_source(graph, outputs, target):
    """The emitted ``step`` for a target (``'python'``, ``'rows'``, ``'numba'``)."""
    return emit(graph, outputs, ["t", "h", "x", "u"], TARGETS[target], name="step", scalars=("t", "h"),
                params=("torque",))
