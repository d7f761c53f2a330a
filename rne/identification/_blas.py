"""One BLAS thread for the decompositions of identification.

The factorizations here (QR with pivoting of a few thousand rows by a few
hundred columns, SVDs, least squares) are faster on one BLAS thread than on
several on the machines measured (`benchmarks/bench_identification.py`):
the threads' synchronisation costs more than they share out at these sizes,
and far more on a loaded machine.  threadpoolctl, where it is installed (the
``identify`` extra), limits OpenBLAS, MKL or BLIS for the duration of a call;
without it the BLAS runs as configured.
"""

from __future__ import annotations

import contextlib
import sys

_CONTROLLER = []


def blas_threads():
    """A context limiting the BLAS to ``rne.identification.BLAS_THREADS`` threads (a no-op without threadpoolctl).

    ``BLAS_THREADS`` is 1 by default; None leaves the BLAS as configured (e.g.
    by ``OPENBLAS_NUM_THREADS``).
    """
    package = sys.modules.get(__name__.rpartition(".")[0])          # the setting lives on the package
    threads = getattr(package, "BLAS_THREADS", 1)
    if threads is None:
        return contextlib.nullcontext()
    if not _CONTROLLER:
        try:
            import scipy.linalg  # noqa: F401  (its BLAS must be loaded before the libraries are listed)
            from threadpoolctl import ThreadpoolController
        except ImportError:
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    controller = _CONTROLLER[0]
    if controller is None:
        return contextlib.nullcontext()
    return controller.limit(limits=int(threads), user_api="blas")
