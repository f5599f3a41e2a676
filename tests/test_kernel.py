"""The per-step kernel of the sampled stack (`ftc/_kernel.py`) on the
4-sensor example: loaded by path it steps exported gains without
python-control, PICOS or the toolbox, and its numpy fallback gives the
compiled results."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import ftc

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def ex():
    return ftc.examples.four_sensor_example()


def test_exported_gains_step_without_control_or_picos(ex, tmp_path):
    # A fresh interpreter loads ftc/_kernel.py by path and the saved gains,
    # steps them without python-control, PICOS or the rest of the
    # toolbox, and gives the stack's results.  In numpy: numba's cache of
    # this checkout's kernel would name (and import) the package.
    stack = ftc.sample_stack(ex.loop, 0.01)
    stack.save(tmp_path / 'gains')
    x0 = stack.initial_state(ex.X0)
    np.save(tmp_path / 'x0.npy', x0)
    want = stack.step(x0, np.ones(4), 0.5, ex.yd)
    code = f"""
import sys, importlib.util, numpy as np
spec = importlib.util.spec_from_file_location(
    'kernel', {str(ROOT / 'ftc' / '_kernel.py')!r})
kernel = importlib.util.module_from_spec(spec); spec.loader.exec_module(kernel)
gains = kernel.Gains({str(tmp_path / 'gains')!r})
x, u, d = gains.step(np.load({str(tmp_path / 'x0.npy')!r}), np.ones(4), 0.5,
                     {ex.yd.tolist()!r})
np.save({str(tmp_path / 'out.npy')!r}, np.concatenate([x, u, d]))
print(*[m in sys.modules for m in ('control', 'picos', 'ftc', 'design')])
"""
    env = dict(os.environ, FTC_NO_NUMBA='1')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True,
                         text=True, timeout=300, check=True,
                         env=env).stdout.split()
    assert out == ['False'] * 4
    got = np.load(tmp_path / 'out.npy')
    assert np.allclose(got, np.concatenate(want), rtol=1e-12, atol=1e-14)


def test_kernel_compiles_without_a_writable_cache():
    # Where numba finds no cache directory it can write, the kernel is
    # compiled for the process instead of failing at import.
    pytest.importorskip('numba')
    code = """
import numba.core.caching as caching
caching.CacheImpl._locator_classes = []
import numpy as np
from ftc import _kernel
h = _kernel.grades(np.eye(2), np.array([0.0, 1.0, 0.0]), 0.5)
print(type(_kernel.grades._cache).__name__, h.tolist())
"""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    env.pop('FTC_NO_NUMBA', None)
    out = subprocess.run([sys.executable, '-c', code], env=env, check=True,
                         timeout=300, capture_output=True, text=True)
    assert out.stdout.split() == ['NullCache', '[0.5,', '0.5]']


def test_numpy_fallback_matches_kernel(ex, tmp_path):
    # The same stack stepped without numba gives the compiled results.
    stack = ftc.sample_stack(ex.loop, 0.01)
    stack.save(tmp_path / 'gains')
    x = stack.initial_state(ex.X0)
    ys = np.random.default_rng(2).normal(size=(20, 4))
    ref = []
    for k, y in enumerate(ys):
        x, u, d = stack.step(x, y, 0.01 * k, ex.yd)
        ref.append(np.concatenate([x, u, d]))
    np.save(tmp_path / 'ys.npy', ys)
    code = f"""
import numpy as np, ftc
stack = ftc.load_stack({str(tmp_path / 'gains')!r})
assert not ftc.HAVE_NUMBA
x = stack.initial_state(np.load({str(tmp_path / 'x0.npy')!r}))
out = []
for k, y in enumerate(np.load({str(tmp_path / 'ys.npy')!r})):
    x, u, d = stack.step(x, y, 0.01 * k, {ex.yd.tolist()!r})
    out.append(np.concatenate([x, u, d]))
np.save({str(tmp_path / 'out.npy')!r}, np.array(out))
"""
    np.save(tmp_path / 'x0.npy', ex.X0)
    env = dict(os.environ, FTC_NO_NUMBA='1', PYTHONPATH=str(ROOT))
    subprocess.run([sys.executable, '-c', code], env=env, check=True,
                   timeout=300, capture_output=True)
    got = np.load(tmp_path / 'out.npy')
    assert np.allclose(got, np.array(ref), rtol=1e-10, atol=1e-12)


def test_plausibility_weights_by_the_largest_relative_estimate():
    from ftc import _kernel
    limit = np.array([1.0, 2.0, np.inf])
    # Columns: within both limits; 1.5 times the second's; 2.5 times the
    # first's; a NaN estimate; anything on the unchecked sensor.
    xfw = np.array([[0.9, 0.2, -2.5, np.nan, 0.0],
                    [-1.0, -3.0, 0.0, 0.0, 0.0],
                    [5.0, 0.0, 0.0, 0.0, 1e300]])
    g = _kernel.plausibility(xfw, limit)
    np.testing.assert_allclose(g, [1.0, 0.5, 0.0, 0.0, 1.0], rtol=0,
                               atol=1e-15)


@given(st.floats(0.0, 10.0), st.floats(1.0, 3.0))
def test_plausibility_falls_with_the_estimate(a, k):
    # Continuous and never rising as every estimate grows by k.
    from ftc import _kernel
    limit = np.array([0.5, 4.0])
    x = np.array([[a], [-3 * a]])
    g0, g1 = _kernel.plausibility(x, limit)[0], _kernel.plausibility(
        k * x, limit)[0]
    assert 0.0 <= g1 <= g0 <= 1.0
    assert g0 == pytest.approx(min(1.0, max(0.0, 2.0 - 2.0 * a)))


def test_gains_with_fault_limits_only_leave_the_states_unchecked():
    # Gains exported when the fade read the fault estimates alone carry p
    # limits; the kernel's check reads [xhat (n); x_fw (p)], so `pack`
    # puts n unchecked states in front.
    from ftc import _kernel
    old = {'est.V': np.zeros((2, 3, 2)), 'est.limit': np.array([1.0, 2.0])}
    args = _kernel.pack(old, {'ints': {}, 'sample_time': 0.01})['arrays']
    where = [f"{pre}.{key}" for pre in ('det', 'iso', 'est', 'pio', 'ctl')
             for key, _, _ in _kernel.SPEC[pre]].index('est.limit')
    np.testing.assert_array_equal(args[where],
                                  [np.inf, np.inf, np.inf, 1.0, 2.0])
    assert old['est.limit'].size == 2          # the caller's arrays stay


@pytest.mark.parametrize('limit, weight', [
    ([np.inf, np.inf, np.inf, 2.0], 0.5),     # dhat 3 at 1.5 limits
    ([np.inf, np.inf, np.inf, 4.0], 1.0),
    ([np.inf, np.inf, np.inf], 1.0)])         # older gains: dhat unchecked
def test_the_kernel_fades_on_the_disturbance_estimate(limit, weight):
    # One design, n = 2 states, p = 1 fault, q = 1 disturbance: outputs
    # [xhat (2); x_fw; dhat] = Cx x, with dhat = 3.  The fault and
    # disturbance estimates fade by clip(2 - 3 / limit, 0, 1); the state
    # estimate never does.
    from ftc import _kernel
    x = np.array([1.0, 2.0, 3.0])
    Cx = np.array([[[1.0, 0, 0], [0, 1.0, 0], [0.5, 0, 0], [0, 0, 1.0]]])
    bus = np.zeros(4)
    _kernel._estimator_out(
        0, bus, x, np.zeros((1, 1, 1, 1, 1)), np.zeros(0, dtype=np.int64),
        np.arange(4, dtype=np.int64), Cx, np.zeros((1, 4, 0)),
        np.zeros((1, 4)), np.array([[0, 3]], dtype=np.int64),
        np.array([0], dtype=np.int64), np.array([-1], dtype=np.int64),
        np.zeros((1, 2, 1)), np.array(limit))
    np.testing.assert_allclose(bus, [1.0, 2.0, 0.5 * weight, 3.0 * weight])
