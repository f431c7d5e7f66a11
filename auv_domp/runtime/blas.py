"""One BLAS thread for every auv_domp process.

The long-horizon solver path multiplies small matrices through NumPy's BLAS (OpenBLAS here);
with its default of one thread per core, on a loaded 2-core machine Np = Nc = 100 took 6.8 to
103 ms median per step (p99 690 ms) instead of 3.3 to 3.9 ms with one thread (issue 12). The
nodes, ``auv-domp`` and the sweep workers call :func:`single_threaded_blas` at start, so no
user has to set ``OPENBLAS_NUM_THREADS``.
"""

from __future__ import annotations

import numpy  # noqa: F401  (loads NumPy's BLAS, so that the limit reaches it)
import scipy.linalg  # noqa: F401  (and SciPy's, which may be another library)

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # a rosdep install: rosdistro has no rule for threadpoolctl
    threadpool_limits = None

_LIMITS = None


def single_threaded_blas() -> bool:
    """Limit the BLAS libraries of NumPy and SciPy to one thread in this process
    (idempotent; threadpoolctl reaches only libraries already loaded, hence the imports).
    False when threadpoolctl is not installed (``pip install threadpoolctl``, the ``blas``
    extra): BLAS then keeps its own thread count (``OPENBLAS_NUM_THREADS=1`` sets it)."""
    global _LIMITS
    if threadpool_limits is None:
        return False
    if _LIMITS is None:
        _LIMITS = threadpool_limits(limits=1, user_api='blas')
    return True
