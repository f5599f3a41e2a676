"""One BLAS thread for a process that designs and simulates.

Every matrix of the method is small (at most a few dozen rows): a second
BLAS thread cannot speed a product up, and on a busy machine a call that
hands half of a product to it waits for a core.  Measured on the 2-core
machine under load: `ftc.sample_stack` took 1.5 s of CPU with two
threads and 0.3 s with one; in a `paper` case of a campaign worker the
helper threads used 0.5 s of CPU beside 5.5 s in the case's own thread
(0.04 s with one), and side by side they wait for the core the other
worker holds.  The paper's ``results.json`` is the same to the last digit
either way.  The command line enters it for the whole command, a
campaign's process-pool workers for good (Dask's nanny already sets
``OPENBLAS_NUM_THREADS = 1``).
"""

import contextlib

__all__ = ['one_blas_thread']


def one_blas_thread():
    """A context manager that limits BLAS to one thread (threadpoolctl).

    Examples
    --------
    >>> from ftc.hfv._threads import one_blas_thread
    >>> with one_blas_thread():
    ...     pass
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:                 # pragma: no cover - a dependency
        return contextlib.nullcontext()
    return threadpool_limits(1, user_api='blas')
