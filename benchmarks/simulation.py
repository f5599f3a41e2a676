"""Closed-loop simulation time: interconnect, the fused path, hand-written.

The loop has the paper's size: 5 states and 5 sensors, the detection
observer, the bank of 10 isolation observers (2 faults of 5), the adaptive
augmented observer and the FTC controller, here on the two-rule teaching
model.  It is simulated for 60 s with 6001 output points three ways:

* ``interconnect``: `ftc.simulate(..., method='interconnect')`, that is
  `control.input_output_response` on the `control.interconnect` loop;
* ``fused``: `ftc.simulate(..., method='fused')`, the same blocks;
* ``hand-written``: `scipy.integrate.solve_ivp` on one right-hand side
  written directly from the design matrices, its main outputs
  (measurements, residuals, fault estimates) computed afterwards in numpy
  over all time points at once.

All three split at the same events and use RK45 with the same tolerances;
the script checks that they agree, then prints medians and the ratios of
the goals: fused at least 5x faster than interconnect, and within 1.5x of
the hand-written right-hand side.

Then the sampled-data loop (`ftc.simulate_sampled`: the blocks as a
`ftc.SampledStack`, the plant by RK4 between samples) at Ts = 1 ms,
against the fused path (goal: at least 10x faster, under 1 s), one step of
the stack alone over 10^5 steps (goal: under 20 us), and the diagnosis
(alarm time, decided set and its time) at 1 ms and 10 ms next to the
fused path's.

Usage::

    python benchmarks/simulation.py [--repeat 3] [--tfinal 60]
    python benchmarks/simulation.py --sampled-only   # skips interconnect
"""

import argparse
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

import design
import ftc
import fuzzyt2

SENSORS = ['V', 'gamma', 'h', 'alpha', 'q']


def build():
    """Designs, blocks and loop of the benchmark."""
    model = fuzzyt2.examples.paper_two_rule_system()
    D = np.array([0, 0, 0, 0, np.pi / 60])
    Fw = np.array([0.1, 0, 0.3, 0, 0]) * 0.01
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1.0
    kw = dict(decay=0.02, lipschitz=0.01, active=0.0)
    nom = design.nominal_controller(model, active=0.0)
    det_d = design.lipschitz_observer(model, **kw)
    bank = design.isolation_bank(model, faults=2, **kw)
    est_d = design.augmented_observer(model, D, F=F, decay=0.02,
                                      lipschitz=0.01)
    faults = {'V': ftc.SensorFault('bias', 20.0, 1.0),
              'h': ftc.SensorFault('sinusoid', 25.0, 0.5, omega=1.07,
                                   phase=-2.0)}

    def d(t):
        return 0.04 * np.sin(1.05 * t + 2.64)
    plant = ftc.create_plant_iosystem(model, D=D, sensors=SENSORS)
    sens = ftc.create_sensor_iosystem(SENSORS, faults, noise_gain=Fw)
    dist = ftc.create_disturbance_iosystem(d)
    yd = np.array([0.1, 0, 0.1, 0, 0])
    ref = ftc.create_reference_iosystem(yd, [f"yd_{s}" for s in SENSORS])
    thr = design.threshold(det_d, epsilon=0.05)
    det = ftc.create_detection_iosystem(model, det_d, thr, 'rms', 0.5)
    iso = ftc.create_isolation_iosystem(model, bank, thresholds=0.05,
                                        tau=0.5)
    est = ftc.create_augmented_observer_iosystem(model, est_d)
    ctrl = ftc.create_fuzzy_controller_iosystem(model, nom, ftc=True, D=D)
    loop = ftc.create_ftc_loop(plant, sens, ctrl, disturbance=dist,
                               reference=ref, detector=det, isolation=iso,
                               estimator=est)
    X0 = ftc.initial_state(loop, np.zeros(5), yd)
    return dict(model=model, D=D, Fw=Fw, nom=nom, det=det_d, bank=bank,
                est=est_d, faults=faults, d=d, yd=yd, loop=loop, X0=X0,
                blocks=dict(det=det, iso=iso, est=est, ctrl=ctrl))


def handwritten(b):
    """One right-hand side of the whole loop, from the design matrices."""
    model, D, Fw = b['model'], b['D'], b['Fw']
    A = np.stack([r.A for r in model.rules])
    B = np.stack([r.B for r in model.rules])
    near = fuzzyt2.examples.paper_sets()[0]
    faults, d, yd = b['faults'], b['d'], b['yd']
    n = 5
    Hd = np.stack(b['det'].gains['H'])
    thr = design.threshold(b['det'], epsilon=0.05)
    tau_ev = 0.5
    # Bank, padded as in the block.
    obs = [o for o in b['bank'] if o.isolable]
    M = len(obs)
    Pi, R = np.zeros((M, n, n)), np.zeros((M, n, n))
    Hb = np.zeros((M, 2, n, 5))
    kept = np.zeros((M, 5))
    for m, o in enumerate(obs):
        k = o.result.info['projection'].shape[0]
        Pi[m, :k] = o.result.info['projection']
        R[m, :, :k] = o.result.info['reconstruction']
        kept[m, list(o.kept)] = 1
        for i, Hi in enumerate(o.result.gains['H']):
            Hb[m, i, :k][:, list(o.kept)] = Hi
    g = b['est'].gains
    Me, Ne, U, V, Cau, G2 = (np.stack(g['M']), np.stack(g['N']), g['U'],
                             g['V'], g['C_au'], g['Gamma2'])
    Nau = Cau.shape[1]
    nom = b['nom']
    K = np.stack(nom.gains['K'])
    Bp = np.stack([np.linalg.pinv(x) for x in B])
    GP = nom.info['Gamma1'] @ nom.variables['P_c']
    tau = 0.05
    # Detection: estimate, RMS filter, time in alarm.
    sl = dict(x=slice(0, 5), det=slice(5, 12), iso=slice(12, 12 + M * n),
              isof=slice(12 + M * n, 12 + M * n + M),
              isoe=slice(12 + M * n + M, 12 + M * n + 2 * M),
              isoa=slice(12 + M * n + 2 * M, 12 + M * n + 3 * M),
              ison=12 + M * n + 3 * M)
    e0 = sl['ison'] + 1
    sl.update(est=slice(e0, e0 + Nau + 1 + 5 + 1),
              ctrl=slice(e0 + Nau + 7, e0 + Nau + 7 + 10))

    def grades(gam):
        lo, up = near(gam)
        return np.stack([lo + up, 2.0 - lo - up], -1) / 2.0

    def measured(t, x, w):
        y = x.copy()
        y += Fw * w
        for s, f in faults.items():
            y[SENSORS.index(s)] += f.value(t, y[SENSORS.index(s)] - Fw[
                SENSORS.index(s)] * w)
        return y

    def rhs(t, z, w):
        x = z[sl['x']]
        ym = measured(t, x, w)
        # Estimator outputs (compensation, disturbance).
        xi = z[sl['est']][:Nau]
        dhat = z[sl['est']][Nau]
        wf = z[sl['est']][Nau + 1:Nau + 6]
        xau = xi + V @ ym
        xfw = Cau[:, n:] @ xau[n:]
        # Controller.
        nu_, wc = z[sl['ctrl']][:5], z[sl['ctrl']][5:]
        yc = ym - xfw
        e = yc - yd
        de = (e - wc) / tau
        hc = grades(yc[1])
        ff = nu_ + np.einsum('rij,j->ri', A, yd) + (D * dhat)
        u = -hc @ (np.einsum('rmn,n->rm', K, e) +
                   np.einsum('rmn,rn->rm', Bp, ff))
        dz = np.empty_like(z)
        h = grades(x[1])
        dz[sl['x']] = np.einsum('r,rij,j->i', h, A, x) + \
            np.einsum('r,rij,j->i', h, B, u) + D * d(t)
        # Detection.
        xd = z[sl['det']][:5]
        hd = grades(xd[1])
        ed = xd - ym
        dz[sl['det']][:5] = np.einsum('r,rij,j->i', hd, A, xd) + \
            np.einsum('r,rij,j->i', hd, B, u) + \
            np.einsum('r,rij,j->i', hd, Hd, ed)
        dz[sl['det']][5] = (ed @ ed - z[sl['det']][5]) / tau_ev
        dz[sl['det']][6] = 1.0 if np.sqrt(max(z[sl['det']][5], 0.0)) > \
            thr(t) else 0.0
        # Bank.
        Z = z[sl['iso']].reshape(M, n)
        X = np.einsum('mab,mb->ma', R, Z)
        hb = grades(X[:, 1])
        F_ = np.einsum('mr,rij,mj->mi', hb, A, X) + \
            np.einsum('mr,rij,j->mi', hb, B, u)
        E = X - ym
        dZ = np.einsum('mab,mb->ma', Pi, F_) + \
            np.einsum('mr,mrap,mp->ma', hb, Hb, E * kept)
        dz[sl['iso']] = dZ.reshape(-1)
        # The paper's epsilon on each reduced residual norm: time above it
        # (evidence) and time since enabled (always, without a gate).
        raw = np.linalg.norm(E * kept, axis=1)
        filt = z[sl['isof']]
        dz[sl['isof']] = (raw ** 2 - filt) / tau_ev
        dz[sl['isoe']] = np.sqrt(np.maximum(filt, 0)) > 0.05
        dz[sl['isoa']] = z[sl['isoe']] >= 1.0   # time since fired (hold 1 s)
        dz[sl['ison']] = 1.0
        # Augmented observer (PD law, rho = 0).
        he = grades(xau[1])
        Mt = np.einsum('r,rab->ab', he, Me)
        Nt = np.einsum('r,rap->ap', he, Ne)
        Bu = np.einsum('r,rij,j->i', he, B, u)
        ey = Cau @ xau - ym
        dw = (ey - wf) / tau
        ddh = -(G2 @ (ey + dw))[0]
        dz[sl['est']][:Nau] = Mt @ xi + Nt @ ym + U @ Bu + U @ D * dhat
        dz[sl['est']][Nau] = ddh
        dz[sl['est']][Nau + 1:Nau + 6] = dw
        dz[sl['est']][Nau + 6] = (ddh - z[sl['est']][Nau + 6]) / tau
        dz[sl['ctrl']] = np.concatenate([GP @ (e + de), de])
        return dz
    rhs.parts = (sl, R, kept, V, Cau)
    return rhs, sl


def run_handwritten(b, T, W, events, kw):
    rhs, sl = handwritten(b)
    rhs_parts = rhs.parts
    states = np.zeros((b['X0'].size, T.size))
    x = b['X0'].copy()
    cuts = [T[0]] + [e for e in events if T[0] < e < T[-1]] + [T[-1]]

    def w_at(t):
        idx = np.clip(np.searchsorted(T, t, side='left'), 1, len(T) - 1)
        frac = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
        return W[idx - 1] * (1.0 - frac) + W[idx] * frac

    for a, c in zip(cuts[:-1], cuts[1:]):
        inside = (T >= a) & ((T < c) | (c == T[-1]))
        grid = np.unique(np.concatenate([[a], T[inside], [c]]))
        sol = solve_ivp(lambda t, z: rhs(t, z, w_at(t)), (a, c), x,
                        t_eval=grid, method='RK45', **kw)
        pick = np.isin(grid, T[inside])
        states[:, inside] = sol.y[:, pick]
        x = sol.y[:, -1]
    return states, bulk_outputs(b, rhs_parts, T, W, states)


def bulk_outputs(b, parts, T, W, states):
    """The loop's main outputs at all times at once: measurements,
    detection residual, bank residuals, fault estimates."""
    sl, R, kept, V, Cau = parts
    n = 5
    X = states[sl['x']]
    ym = X + b['Fw'][:, None] * W[None, :]
    for s, f in b['faults'].items():
        ym[SENSORS.index(s)] += [f.value(t, 0.0) for t in T]
    r_det = np.linalg.norm(states[sl['det']][:n] - ym, axis=0)
    M = R.shape[0]
    Z = states[sl['iso']].reshape(M, n, -1)
    E = np.einsum('mab,mbt->mat', R, Z) - ym[None]
    rr_bank = np.linalg.norm(E * kept[:, :, None], axis=1)
    Nau = V.shape[0]
    xau = states[sl['est']][:Nau] + V @ ym
    xfw = Cau[:, n:] @ xau[n:]
    return dict(ym=ym, r_det=r_det, rr_bank=rr_bank,
                xfw=xfw)


def sampled(b, T, W, t_fused, r_fused, repeat):
    """The sampled-data loop and the stack's step, against the fused path."""
    loop = b['loop']
    print(f"sampled stack: numba kernel {'on' if ftc.HAVE_NUMBA else 'off'}")
    stack = ftc.sample_stack(loop, 1e-3)
    # The first call compiles (or loads the cached kernel): not timed.
    ftc.simulate_sampled(loop, T[:3], b['X0'], U=W[:, :3], stack=stack)
    t_s, r_s = timed(lambda: ftc.simulate_sampled(
        loop, T, b['X0'], U=W, stack=stack), repeat)
    steps = int(round((T[-1] - T[0]) / stack.sample_time))
    # One step of the stack alone: measurements and references of the
    # sampled run, repeated to 10^5 steps.
    ins = np.stack([ftc.signal(r_s, s) for s in stack.input_labels], axis=1)
    ins = np.resize(ins, (100_000, ins.shape[1]))
    x0 = stack.initial_state(b['X0'])
    # The first run compiles (a cold numba cache): not timed either.
    stack.run(ins[:10, :5], 0.0, ins[:10, 5:], x0)
    start = time.perf_counter()
    stack.run(ins[:, :5], 0.0, ins[:, 5:], x0)
    per_step = (time.perf_counter() - start) / ins.shape[0]
    print(f"sampled loop (Ts = 1 ms, {steps} steps): {t_s:.3f} s; "
          f"fused/sampled {t_fused / t_s:.1f}x [>= 10], [< 1 s]")
    print(f"stack step over 1e5 steps: {per_step * 1e6:.1f} us [< 20]")
    names = b['blocks']['iso'].ftc.sensors
    for Ts, resp in ((1e-3, r_s), (1e-2, ftc.simulate_sampled(
            loop, T, b['X0'], U=W, sample_time=1e-2))):
        print(f"diagnosis at Ts = {Ts * 1e3:g} ms: alarm "
              f"{ftc.alarm_time(resp)} (fused {ftc.alarm_time(r_fused)}), "
              f"decision {ftc.isolation_decision(resp, names)} (fused "
              f"{ftc.isolation_decision(r_fused, names)})")


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--tfinal', type=float, default=60.0)
    parser.add_argument('--sampled-only', action='store_true',
                        help='only the fused path and the sampled loop')
    args = parser.parse_args(argv)
    b = build()
    loop = b['loop']
    T = np.linspace(0.0, args.tfinal, int(round(args.tfinal * 100)) + 1)
    W = ftc.noise_signal(T, channels=1, seed=0)[1]
    events = ftc.loop_events(loop, T[-1])
    kw = dict(rtol=1e-6, atol=1e-8)
    print(f"closed loop: {loop.nstates} states, {len(loop.syslist)} blocks, "
          f"{T.size} output points over {T[-1]:g} s, events {events}")
    t_fused, r_fused = timed(lambda: ftc.simulate(
        loop, T, b['X0'], U=W, method='fused', **kw), args.repeat)
    sampled(b, T, W, t_fused, r_fused, args.repeat)
    if args.sampled_only:
        return 0
    t_hand, (xs_hand, _) = timed(
        lambda: run_handwritten(b, T, W[0], events, kw), args.repeat)
    t_ic, r_ic = timed(lambda: ftc.simulate(
        loop, T, b['X0'], U=W, method='interconnect', **kw),
        max(1, args.repeat // 3))
    Xf, Xi = np.asarray(r_fused.states), np.asarray(r_ic.states)
    scale = np.maximum(np.abs(Xi).max(axis=1, keepdims=True), 1e-3)
    print(f"agreement: fused vs interconnect "
          f"{np.max(np.abs(Xf - Xi) / scale):.1e}, hand-written vs fused "
          f"{np.max(np.abs(xs_hand - Xf) / scale):.1e} (relative to each "
          f"state's range)")
    print(f"{'method':>14} {'median s':>9}")
    for name, val in (('interconnect', t_ic), ('fused', t_fused),
                      ('hand-written', t_hand)):
        print(f"{name:>14} {val:9.2f}")
    print(f"ratios: interconnect/fused {t_ic / t_fused:.1f}x [>= 5]; "
          f"fused/hand-written {t_fused / t_hand:.2f} [<= 1.5]")
    # The blocks' own code is shared by both loop paths, so the first goal
    # can only be met if interconnect/hand-written is above 5 x the second
    # ratio; print it so a run shows whether the two goals are compatible.
    print(f"context: interconnect/hand-written {t_ic / t_hand:.1f}x; the "
          f"first goal needs fused/hand-written <= {t_ic / t_hand / 5:.2f}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
