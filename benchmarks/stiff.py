"""A stiff loop: the winged cone's FTC loop, RK45 against BDF.

On the nonlinear winged cone (`nonlinear` scenario) the alpha&q estimator's
block has a mode near -1200 1/s, so RK45's steps are held by that mode's
stability (about 2.5 ms) in every run.  The script builds that scenario's
designs once, simulates its FTC loop over ``--tfinal`` seconds (the V fault
from 20 s and the h fault from 25 s when the span reaches them) with
`ftc.simulate(..., method='fused')` and each integrator at the scenario's
tolerances, and prints the wall time, the number of right-hand-side
evaluations (the integrator's and the Jacobian's), the ratio (goal: BDF at
least 2x faster than RK45), and how far the two runs' outputs are apart,
relative to each output's size.

Usage::

    python benchmarks/stiff.py [--tfinal 30] [--repeat 1]
"""

import argparse
import statistics
import time

import numpy as np

import ftc
from ftc import hfv
from ftc.hfv.casestudy import build_case
from ftc.sources import noise_signal


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--tfinal', type=float, default=30.0)
    parser.add_argument('--repeat', type=int, default=1)
    args = parser.parse_args()
    sc = hfv.load_scenario('nonlinear')
    case = build_case(sc, 'clarabel', None, None, faultfree=False,
                      workers=1)
    loop = case.loops['ftc']
    T = np.arange(0.0, args.tfinal + 0.005, sc['output_step'])
    tw, w = noise_signal(T, 1, sc['noise']['std'], sc['seed'],
                         dt=sc['noise']['sample'])
    W = np.interp(T, tw, w[0])[None, :]
    params = {'switch_time': sc['structure']['switch_time']}
    fused_rhs = ftc.FusedLoop.rhs
    calls = [0]

    def counted(self, t, x, u):
        calls[0] += 1
        return fused_rhs(self, t, x, u)
    ftc.FusedLoop.rhs = counted
    runs = {}
    for method in ('RK45', 'BDF'):
        times = []
        for _ in range(args.repeat):
            calls[0] = 0
            t0 = time.perf_counter()
            resp = ftc.simulate(
                loop, T, case.X0, U=W, params=params, method='fused',
                **dict(hfv.integration_options(sc),
                       solve_ivp_method=method))
            times.append(time.perf_counter() - t0)
        runs[method] = statistics.median(times), calls[0], resp
        print(f"{method:5s} {runs[method][0]:7.1f} s  {calls[0]:7d} "
              f"right-hand sides")
    ftc.FusedLoop.rhs = fused_rhs
    a, b = runs['RK45'][2].outputs, runs['BDF'][2].outputs
    scale = np.maximum(np.abs(a).max(axis=1), 1e-9)
    worst = np.max(np.abs(a - b).max(axis=1) / scale)
    labels = list(runs['RK45'][2].output_labels)
    k = int(np.argmax(np.abs(a - b).max(axis=1) / scale))
    ratio = runs['RK45'][0] / runs['BDF'][0]
    print(f"RK45 / BDF time: {ratio:.2f} (goal >= 2)  "
          f"[{'met' if ratio >= 2 else 'NOT met'}]")
    print(f"largest output difference: {worst:.2e} of its size "
          f"({labels[k]})")


if __name__ == '__main__':
    main()
