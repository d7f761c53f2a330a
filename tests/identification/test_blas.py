"""The decompositions on one BLAS thread (rne.identification._blas)."""

import pytest


def test_decompositions_run_on_one_blas_thread():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from rne.identification._blas import blas_threads

    with blas_threads():
        inside = [d["num_threads"] for d in threadpoolctl.threadpool_info() if d["user_api"] == "blas"]
    assert inside and all(k == 1 for k in inside)
