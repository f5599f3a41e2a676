"""Independent calls in forked worker processes, the results in order.

The method's designs for different faulty sets, and the case study's
loops, share nothing but their inputs: on a machine with more than one
core they can be computed side by side.  The workers are forked, so the
task need not be picklable (a closure over a fuzzy model with lambdas is
fine); only its results travel back, pickled.  Each call computes exactly
what it computes serially, so the results are the same.
"""

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

__all__ = ['available_cores', 'idle_cores', 'forked_map']

_TASK = None


def _call(i):
    return _TASK(i)


def available_cores():
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:              # pragma: no cover - not Linux
        return os.cpu_count() or 1


def idle_cores():
    """The available cores that the 1-minute load average leaves idle
    (at least 1): side by side pays only on cores no other work needs (on
    the 2-core machine busy with a campaign, two workers made the paper's
    run slower)."""
    cores = available_cores()
    try:
        load = os.getloadavg()[0]
    except OSError:                     # pragma: no cover - no load average
        load = 0.0
    return max(1, min(cores, int(cores - load + 0.5)))


def forked_map(task, n, workers=1):
    """``[task(0), ..., task(n - 1)]``, in up to `workers` forked processes.

    Serial with ``workers <= 1``, for a single call, where processes
    cannot be forked, and inside a worker (no nested pools).

    Parameters
    ----------
    task : callable
        ``task(i)``, whose result must be picklable.
    n : int
        Number of calls.
    workers : int, optional
        Processes at most.

    Returns
    -------
    list

    Examples
    --------
    >>> from design._parallel import forked_map
    >>> forked_map(lambda i: i * i, 4, workers=2)
    [0, 1, 4, 9]
    """
    global _TASK
    workers = min(int(workers or 1), n)
    if workers <= 1 or _TASK is not None or \
            'fork' not in multiprocessing.get_all_start_methods():
        return [task(i) for i in range(n)]
    _TASK = task
    try:
        with ProcessPoolExecutor(
                workers, mp_context=multiprocessing.get_context('fork')) as ex:
            return list(ex.map(_call, range(n)))
    finally:
        _TASK = None
