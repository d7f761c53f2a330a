"""`rne.jit`: a model's compiled kernels as functions to call inside ``@numba.njit`` code (``pip install 'rne[fast]'``).

The public functions (`rne.rnea`, `rne.mass_matrix` ...) are for Python
code: they check, choose a path and allocate their result.  A controller
written with numba wants the machine code itself, called from compiled code
with arrays it owns.  ``k = rne.jit(model)`` gives it::

    import numba, numpy as np, rne

    arm = rne.models.puma560()
    k = rne.jit(arm)                          # compiles (or loads from the disk cache) now
    rnea = k.rnea                             # take the kernel out of ``k`` before numba sees it

    @numba.njit
    def computed_torque(t, q, qd):            # tau = M (qdd_d + Kp e + Kd e') + h
        e, ed = np.sin(t) - q, np.cos(t) - qd
        tau = np.empty(q.shape[0])
        rnea(q, qd, -np.sin(t) + 100.0 * e + 20.0 * ed, tau)
        return tau

    rne.simulate(arm, np.zeros(6), np.ones(6), 1.0, torque=computed_torque)   # the whole loop compiled

Each kernel ``k.<name>(inputs..., out) -> bool`` writes its result into
``out`` and returns True, or returns False -- ``out`` then holds nothing
meaningful -- for an input that is not finite, a result that is not finite
(inputs that overflow), a vanishing pivot of the mass matrix (`forward_dynamics`
of a singular model), or an ``out`` of the wrong shape inside numba code.

======================  ======================  =====================================
kernel                  inputs (each ``(n,)``)  ``out``
======================  ======================  =====================================
``rnea``                q, qd, qdd              ``(n,)`` torques [N m or N]
``bias_torques``        q, qd                   ``(n,)`` ``C qd + g + F(qd)``
``gravity_torques``     q                       ``(n,)`` ``g(q)``
``forward_dynamics``    q, qd, tau              ``(n,)`` accelerations
``mass_matrix``         q                       ``(n, n)``, C-contiguous
``fkine``               q                       ``(4, 4)``, C-contiguous
``jacobian``            q                       ``(6, n)``, C-contiguous, rows ``(v, w)``
======================  ======================  =====================================

The results are those of the public functions with the same model, to
rounding (the model's gravity, friction and armature; ``fkine`` and
``jacobian`` of the ``link``, ``tool`` and ``frame`` given to `jit`).

Two ways in:

* **Inside numba code** the kernels are plain numba functions: bind them to
  a global or closure variable (``rnea = k.rnea``) or pass them as arguments
  of an ``@numba.njit`` function, and call them; numba compiles a direct
  call to the machine code (``k.rnea.raw`` is that numba function).  The
  types are checked when numba compiles the caller (1-D float64 arrays of any
  layout for the inputs and the 1-D ``out``; C-contiguous 2-D float64 for the
  matrices), the sizes and values at run time: the status is the contract
  there.  ``k`` itself (the `Kernels` object) is a Python object numba does
  not know: read its attributes outside the compiled function.
* **From Python** the same call checks its arguments first, with the public
  functions' errors: a TypeError for arrays that are not real numbers, a
  ValueError for a shape that is not one state of this model (joint arrays
  and lists are converted to float64, as the public functions do); ``out``
  must be a writable float64 array of the table's shape (TypeError,
  ValueError).  Values are not checked: a non-finite input returns False.

Compiling a model's seven kernels takes a few seconds the first time (the
``"rne"`` logger says so at INFO, with the estimate and the cache); they are
kept in the disk cache (`rne.codegen.diskcache`), so a later process loads
them in milliseconds.
"""

from __future__ import annotations

import hashlib
import sys
import time
from typing import TYPE_CHECKING, Any, Iterable

import numpy as np
from numpy.typing import ArrayLike

from ._checks import _numeric, check_model
from .codegen import cache, compiled, policy
from .kinematics import kind_options
from .simulation.progress import notice, report
from ._typing import Frame, LinkRef

if TYPE_CHECKING:
    from .model import Model

__all__ = ["jit", "Kernels", "JitKernel", "KERNELS"]

#: The kernels of `Kernels`: name -> (kind, input names, out shape as a function of n).
KERNELS = {
    "rnea": ("rnea", ("q", "qd", "qdd"), lambda n: (n,)),
    "bias_torques": ("bias", ("q", "qd"), lambda n: (n,)),
    "gravity_torques": ("gravity", ("q",), lambda n: (n,)),
    "forward_dynamics": ("fd", ("q", "qd", "tau"), lambda n: (n,)),
    "mass_matrix": ("mass", ("q",), lambda n: (n, n)),
    "fkine": ("fkine", ("q",), lambda n: (4, 4)),
    "jacobian": ("jacobian", ("q",), lambda n: (6, n)),
}

#: Estimated time to compile one kernel's module [s], its operations aside (`rne.codegen.policy.COMPILE_PER_OP`),
#: and one wrapper module (measured on two busy cores: 1.4-2.5 s and 0.3-0.7 s).
KERNEL_COMPILE, WRAPPER_COMPILE = 1.0, 0.3

#: The generated module of one kernel: the compiled kernel's ``one`` with the result checked finite,
#: ``out`` in the public function's shape.
_WRAPPER = '''"""rne jit kernel {key}: {name}.  Generated; safe to delete."""
import numpy as np
from numba import njit, boolean, float64
from {module} import one as _one

V = float64[:]


@njit(boolean({in_types}, {out_type}), cache={cache}, nogil=True)
def kernel({args}, out):
{shape_check}    flat = {flat}
    if not _one({args}, flat):
        return False
    for x in flat:
        if not np.isfinite(x):
            return False
    return True
'''


def _wrapper_source(name, key, module, ninputs, shape, cache_flag):
    args = ", ".join(f"a{i}" for i in range(ninputs))
    if len(shape) == 1:
        out_type, check, flat = "V", "", "out"
    else:
        rows, cols = shape
        out_type = "float64[:, ::1]"
        check = f"    if out.shape[0] != {rows} or out.shape[1] != {cols}:\n        return False\n"
        flat = f"out.reshape({rows * cols})"
    return _WRAPPER.format(key=key, name=name, module=module, in_types=", ".join(["V"] * ninputs),
                           out_type=out_type, args=args, shape_check=check, flat=flat, cache=cache_flag)


class JitKernel:
    """One kernel of `Kernels`: a numba function, with argument checks when called from Python.

    Attributes
    ----------
    name : str
        The public function it computes (``'rnea'``, ``'mass_matrix'`` ...).
    raw : numba dispatcher
        ``raw(*inputs, out) -> bool``: the compiled function itself, what numba
        code calls (numba sees a `JitKernel` as this function).
    inputs : tuple of str
        The input names, each an ``(n,)`` array.
    shape : tuple of int
        The shape of ``out``.
    """

    __slots__ = ("name", "raw", "inputs", "shape", "n", "_label", "__weakref__")

    def __init__(self, name: str, raw: Any, inputs: tuple[str, ...], shape: tuple[int, ...], n: int,
                 label: str) -> None:
        self.name, self.raw, self.inputs, self.shape, self.n, self._label = name, raw, inputs, shape, n, label

    @property
    def _numba_type_(self):
        """What numba sees: the type of `raw`, so that numba code calls the machine code directly."""
        from numba import types

        return types.Dispatcher(self.raw)

    def __repr__(self) -> str:
        return f"<rne.jit kernel {self.name}({', '.join(self.inputs)}, out{self.shape}) of {self._label}>"

    def __call__(self, *args: ArrayLike, **kwargs: ArrayLike) -> bool:
        """``kernel(*inputs, out) -> bool`` from Python: the arguments checked, then the compiled call.

        Raises
        ------
        TypeError
            An input that is not real numbers, an ``out`` that is not a
            float64 NumPy array, a wrong number of arguments.
        ValueError
            An input that is not one state ``(n,)`` of this model, an ``out``
            of another shape, read-only, or (2-D) not C-contiguous.
        """
        if kwargs:
            args = self._bind(args, kwargs)
        k, shape1, f64, ndarray = len(self.inputs), (self.n,), np.dtype(np.float64), np.ndarray
        if len(args) == k + 1:
            out = args[k]
            fast = (type(out) is ndarray and out.dtype == f64 and out.shape == self.shape and out.flags.writeable
                    and (len(self.shape) == 1 or out.flags.c_contiguous))
            if fast:
                for x in args[:k]:
                    if type(x) is not ndarray or x.dtype != f64 or x.shape != shape1:
                        fast = False
                        break
            if fast:
                return self.raw(*args)
        return self.raw(*self._checked(args))

    def _bind(self, args, kwargs):
        names = (*self.inputs, "out")
        if len(args) > len(names):
            raise TypeError(f"{self.name}() takes {len(names)} arguments ({', '.join(names)}), got {len(args)}")
        values = dict(zip(names, args))
        for key, value in kwargs.items():
            if key not in names:
                raise TypeError(f"{self.name}() got an unexpected keyword argument {key!r}; its arguments are "
                                f"{', '.join(names)}")
            if key in values:
                raise TypeError(f"{self.name}() got multiple values for argument {key!r}")
            values[key] = value
        missing = [k for k in names if k not in values]
        if missing:
            raise TypeError(f"{self.name}() missing argument(s) {', '.join(map(repr, missing))}")
        return tuple(values[k] for k in names)

    def _checked(self, args):
        """The arguments as the compiled call takes them, or the clear error."""
        n, names = self.n, (*self.inputs, "out")
        if len(args) != len(names):
            raise TypeError(f"{self.name}() takes {len(names)} arguments ({', '.join(names)}), got {len(args)}")
        arrays = []
        for name, value in zip(self.inputs, args):
            if value is None:
                raise TypeError(f"{name} must be an array of shape ({n},), got None")
            arr = _numeric(name, value)                  # the public functions' TypeError / ValueError
            if arr.shape != (n,):
                if arr.ndim >= 2 and arr.shape[-1] == n:
                    raise ValueError(f"{name} must have shape ({n},): one state (rne.jit kernels do not take "
                                     f"batches; rne.{self.name} does), got {arr.shape}")
                raise ValueError(f"{name} must have shape ({n},) for this {n}-joint model, got {arr.shape}")
            arrays.append(np.ascontiguousarray(arr, dtype=np.float64))
        out, want = args[-1], self.shape
        if not isinstance(out, np.ndarray):
            raise TypeError(f"out must be a float64 NumPy array of shape {want} (the result is written into it), "
                            f"got {type(out).__name__}")
        if out.dtype != np.float64:
            raise TypeError(f"out must be a float64 array of shape {want}, got dtype {out.dtype}")
        if out.shape != want:
            raise ValueError(f"out must have shape {want} for this {n}-joint model, got {out.shape}")
        if not out.flags.writeable:
            raise ValueError("out is read-only: pass a writable array (np.empty)")
        if len(want) > 1 and not out.flags.c_contiguous:
            raise ValueError(f"out must be C-contiguous, as np.empty({want}) is (a transposed or sliced view is not)")
        return (*arrays, out if type(out) is np.ndarray else out.view(np.ndarray))


class Kernels:
    """The compiled kernels of one model (`jit`): attributes usable inside numba code and from Python.

    Attributes
    ----------
    rnea, bias_torques, gravity_torques, forward_dynamics, mass_matrix, fkine, jacobian : JitKernel
        See the module docstring; each compiled on first access if `jit`
        was not asked for it.
    n : int
        Joints.
    label : str
        The model's name and size.
    link, frame : the ``link`` and ``frame`` of ``fkine`` and ``jacobian``.
    """

    n: int
    label: str

    def __init__(self, store: Any, options: tuple[tuple[str, Any], ...], link: LinkRef, frame: Frame) -> None:
        self._store, self._options, self.link, self.frame = store, options, link, frame
        self.n, self.label = store.n, store.label

    def __repr__(self) -> str:
        built = [name for name in KERNELS if name in self.__dict__]
        return f"<rne.jit kernels of {self.label}: {', '.join(built) or 'none compiled yet'}>"

    def _estimate(self, names):
        """Estimated seconds to have ``names`` ready: compiles of what is neither loaded nor in the disk cache."""
        seconds, loaded = 0.0, compiled.loaded()
        for name in names:
            kind, options = KERNELS[name][0], self._options.get(name, ())
            digest = compiled.digest(self._store.constants, kind, np.float64, "model", options)
            if f"rne_kernel_{digest}" not in sys.modules and not compiled.on_disk(digest):
                ops = self._store.get(kind, options=options).ops
                seconds += KERNEL_COMPILE + policy.COMPILE_PER_OP * ops + (0.0 if loaded else policy.NUMBA_IMPORT)
                loaded = True
            if not self._wrapper_ready(name, digest):
                seconds += WRAPPER_COMPILE
        return seconds

    @staticmethod
    def _wrapper_key(name, digest):
        return "jit" + hashlib.sha256(f"{name} {digest}".encode()).hexdigest()[:29]

    def _wrapper_ready(self, name, digest):
        key = self._wrapper_key(name, digest)
        return f"rne_kernel_{key}" in sys.modules or compiled.on_disk(key, "kernel")

    def build(self, names: Iterable[str]) -> float:
        """Compile (or load) the kernels ``names`` now; returns the seconds it took."""
        todo = [name for name in names if name not in self.__dict__]
        if not todo:
            return 0.0
        what = "rne.jit kernels " + ", ".join(todo)
        notice(what, self.label, self._estimate(todo))
        began = time.perf_counter()
        for name in todo:
            self.__dict__[name] = self._build(name)
        seconds = time.perf_counter() - began
        report(what, self.label, seconds)
        return seconds

    def _build(self, name):
        kind, inputs, shape = KERNELS[name]
        options, store = self._options.get(name, ()), self._store

        def make():
            comp = store.compiled(kind, options=options, force=True)
            key = self._wrapper_key(name, comp.key)
            out = shape(store.n)
            module, _ = compiled.load_module(key, lambda flag: _wrapper_source(
                name, key, comp.module.__name__, len(inputs), out, flag))
            module.kernel.disable_compile()              # other argument types: numba's TypingError, at once
            return JitKernel(name, module.kernel, inputs, out, store.n, store.label)

        return store.memo(("jit", name, options), make)

    def __getattr__(self, name: str) -> JitKernel:
        if name in KERNELS:
            self.build([name])
            return self.__dict__[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}; its kernels are "
                             f"{', '.join(KERNELS)}")


def jit(model: Model, link: LinkRef = None, tool: ArrayLike | None = None, frame: Frame = "base",
        kinds: Iterable[str] | None = None) -> Kernels:
    """The model's compiled kernels as numba functions, for controllers written with ``@numba.njit``.

    Parameters
    ----------
    model : Model
    link : None, int or str
        The frame of ``fkine`` and ``jacobian`` (as in `rne.fkine`): default
        the last link; e.g. ``"panda_hand_tcp"``.
    tool : array_like, shape (3,) or (4, 4), optional
        A point [m] or pose in that frame.
    frame : 'base', 'tool', int or str
        The axes of ``jacobian``'s rows (as in `rne.jacobian`).
    kinds : sequence of str, optional
        The kernels to compile now, among ``'rnea'``, ``'bias_torques'``,
        ``'gravity_torques'``, ``'forward_dynamics'``, ``'mass_matrix'``,
        ``'fkine'``, ``'jacobian'``; default all of them.  The others are
        compiled on first access.

    Returns
    -------
    Kernels
        One object per model and ``(link, tool, frame)``: a second call
        returns it again.  Its attributes are `JitKernel` objects, called as
        ``k.rnea(q, qd, qdd, out) -> bool`` (see the module docstring for the
        shapes, the status and how to call them inside numba code).

    Raises
    ------
    ImportError
        numba is not installed (``pip install 'rne[fast]'``).
    RuntimeError
        The compiled tier is switched off (``RNE_BACKEND=numpy``).
    ValueError
        An unknown kernel name, link, frame or a bad tool.
    """
    check_model(model)
    if not compiled.available():
        raise ImportError("rne.jit needs numba, which is not installed: pip install 'rne[fast]'")
    if not cache.TIER:
        raise RuntimeError("rne.jit needs the compiled tier, which is off: RNE_BACKEND=numpy is set")
    names = list(KERNELS) if kinds is None else [kinds] if isinstance(kinds, str) else list(kinds)
    for name in names:
        if name not in KERNELS:
            raise ValueError(f"kinds: unknown kernel {name!r}; known: {', '.join(KERNELS)}")
    options = {"fkine": kind_options(model, "fkine", link, tool),
               "jacobian": kind_options(model, "jacobian", link, tool, frame)}
    store = cache.of(model)
    key = ("jit kernels", options["fkine"], options["jacobian"])
    kernels = store.memo(key, lambda: Kernels(store, options, link, frame))
    kernels.build(names)
    return kernels
