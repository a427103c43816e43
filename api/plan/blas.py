"""One BLAS thread in a process that plans: the variables numpy's BLAS libraries read once, when
numpy is imported. A plan's linear algebra is 2 x 2 per pose; more threads only cost (at numpy's
import alone, OpenBLAS's second thread takes a one-shot ``spm-planner plan`` 60 ms of CPU and
5 ms of wall, measured on 2 cores). Standard library only, so that setting them precedes numpy."""

from __future__ import annotations

import os
from collections.abc import MutableMapping

__all__ = ["BLAS_THREAD_VARIABLES", "pin_blas_threads"]

BLAS_THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "BLIS_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


def pin_blas_threads(
    environ: MutableMapping[str, str] = os.environ, *, keep_set: bool = False
) -> list[str]:
    """Each of BLAS_THREAD_VARIABLES set to 1 in ``environ`` (with ``keep_set``, only those it
    does not set already); returns the names it set. Effective only before numpy's import."""
    names = [name for name in BLAS_THREAD_VARIABLES if not (keep_set and name in environ)]
    for name in names:
        environ[name] = "1"
    return names
