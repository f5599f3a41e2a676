"""The one-BLAS-thread limit the command line and campaign workers use."""

from threadpoolctl import threadpool_info, threadpool_limits

from ftc.hfv._threads import one_blas_thread


def _blas():
    return [i['num_threads'] for i in threadpool_info()
            if i['user_api'] == 'blas']


def test_one_blas_thread_inside_and_the_callers_setting_after():
    with threadpool_limits(2, user_api='blas'):
        before = _blas()
        with one_blas_thread():
            assert _blas() and set(_blas()) == {1}
        assert _blas() == before
