"""One BLAS/OpenMP thread per process: the environment every process of this package runs with.

The model's matrices are small (26 reduced DOFs for the paper's spindle, 52 states): a
multi-threaded BLAS spends more on waking its threads than it saves, and the rig's node processes
and a study's workers already share the cores (BENCHMARKS.md: a calibration residual took 0.41 s
wall and 0.81 s CPU with two OpenBLAS threads, 0.28 s and 0.28 s with one). The variables must be
set before numpy loads OpenBLAS, so this module imports nothing but ``os``.
"""

from __future__ import annotations

import os

__all__ = ["SINGLE_THREAD_ENV", "default_to_single_thread"]

SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def default_to_single_thread(env: dict[str, str] | None = None) -> dict[str, str]:
    """Set :data:`SINGLE_THREAD_ENV` in ``env`` (default ``os.environ``) where a variable is not set
    already (a user's own value wins); return ``env``."""
    target = os.environ if env is None else env
    for name, value in SINGLE_THREAD_ENV.items():
        target.setdefault(name, value)
    return target
