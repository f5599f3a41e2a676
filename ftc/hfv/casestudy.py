"""The hypersonic-vehicle case study of the paper's section 4, from a scenario.

`build_case` turns a checked scenario (`hfv.load_scenario`) into the IT2
T-S model of the winged cone and the simulated plant (that model, the same
model of a perturbed vehicle, or the nonlinear winged cone), solves every
design of the method (Theorem 1,
the detection observer, the isolation bank, the adaptive augmented and PI
observers for each isolable pair, the FTC conditions) and assembles the
nominal and the fault-tolerant loops.  `run_case` simulates both and
returns the figures of merit with the keys of the main job's
``results.json``.

Designs that fail are recorded (feasible False, with the error), never
replaced by unverified gains; a pair without an estimator gives no fault
estimate when it is isolated.  States, inputs and outputs are deviations
from the trim at the scenario's reference point.

The bank decides only once detection has alarmed (its evidence is gated
on the detector's latch): with a plant the model does not match, the
bank's residuals can exceed their thresholds on the model error alone.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import hashlib
import json
import time
import warnings
from types import SimpleNamespace

import numpy as np

import design
from design._parallel import forked_map

from ..assembly import create_ftc_loop, initial_state
from ..controllers import create_fuzzy_controller_iosystem
from ..detection import create_detection_iosystem
from ..estimation import (create_augmented_observer_iosystem,
                         create_pi_observer_iosystem)
from ..fixedstep import calibrate_thresholds, simulate_sampled
from ..isolation import (STATUS, AdaptiveThreshold, bank_channels,
                         bank_isolability, create_isolation_iosystem,
                         signature_decision)
from ..metrics import (alarm_time, false_alarms, isolation_decision,
                       isolation_evidence, isolation_timeline, rmse, signal)
from ..plant import create_deviation_iosystem, create_plant_iosystem
from ..protocol import block_info
from ..sampled import UnstableRuleWarning, sample_stack
from ..simulation import simulate
from ..sources import (SensorFault, create_disturbance_iosystem,
                      create_reference_iosystem, create_sensor_iosystem,
                      noise_signal)
from .envelope import (_nominal_run, fault_runs, fuzzy_plant,
                       model_error_signals, model_error_size)
from .vehicle import create_hfv_iosystem, hfv_fuzzy_model

from .scenario import METRICS_DELAY, Scenario, integration_options

__all__ = ['design_case', 'design_key', 'build_case', 'run_case',
           'accuracy_case', 'missed_reasons', 'bank_table',
           'signature_prediction',
           'state_envelope', 'plausible_state',
           'SIGNAL_SCALE', 'STATE_LIMIT', 'REACH_MARGIN']

#: Typical sizes of the five signals (m/s, rad, m, rad, rad/s) used to
#: scale the observer designs and the disturbance law.
SIGNAL_SCALE = np.array([100.0, 0.01, 1000.0, 0.01, 0.01])

#: Output scales of the detection and isolation designs.  Their residuals
#: are compared with a threshold in the sensors' own units (m/s, m), so V
#: and h are left unscaled: scaled by SIGNAL_SCALE, a 3 m altitude error
#: would look negligible to the LMI and the pitch disturbance alone would
#: cross epsilon = 0.5.
RESIDUAL_SCALE = np.array([1.0, 0.01, 1.0, 0.01, 0.01])

#: The estimators' plausible state (``diagnosis.state_limit``), as a
#: multiple of the run's state envelope (`state_envelope`): 0.2 rad on
#: gamma and alpha, 0.2 rad/s on q for the paper's commands.  An estimator
#: whose state estimate leaves it has been handed the wrong set, and its
#: compensation fades (`ftc.create_augmented_observer_iosystem`,
#: departure D36).  See `plausible_state` for where the plant flies
#: beyond it.
STATE_LIMIT = 20.0

#: The plausible state is also at least this multiple of where the
#: nominal loop flies the plant without faults (`plausible_state`).
REACH_MARGIN = 2.0

#: Time constant (s) of the estimator blocks' innovation filter (the PD
#: law's derivative), which their designs' mode bound and the
#: consistency thresholds read too.
ESTIMATOR_TAU = 0.05

#: The PI baseline's disks, as fractions of ``diagnosis.max_rate``: they
#: are tried in turn until one's predicted disturbance error beats no
#: estimate, and the best of those tried is kept (departure D37).
PI_RADII = np.array([1.0, 0.1])

#: Bounds on ``||Gamma_2||`` tried in turn for an estimator whose block
#: would have a mode beyond ``diagnosis.estimator_max_rate`` (D42): the
#: default of `design.augmented_observer` first, then by sqrt(10).
GAMMA_LADDER = (10.0, 10 ** 0.5, 1.0, 10 ** -0.5)


def state_envelope(sc: Scenario) -> np.ndarray:
    """A run's state envelope (deviations): the commanded change plus a
    typical size of each signal for the transients (`SIGNAL_SCALE`).

    Parameters
    ----------
    sc : dict
        A checked scenario (its ``initial`` and ``desired`` states).

    Returns
    -------
    ndarray, shape (5,)
        Per state, in its units.

    Examples
    --------
    >>> hfv.state_envelope(hfv.load_scenario('paper')).tolist()
    [200.0, 0.01, 2000.0, 0.01, 0.01]
    """
    return np.abs(np.array(sc['desired']) - np.array(sc['initial'])) \
        + SIGNAL_SCALE


def plausible_state(sc: Scenario, designs: SimpleNamespace,
                    plant: Any = None) -> np.ndarray:
    """The largest plausible state per entry (the estimators' default
    ``state_limit``, departure D36).

    `STATE_LIMIT` times the run's envelope (`state_envelope`), and at least
    `REACH_MARGIN` times the largest deviation the nominal loop flies the
    case's plant through without faults.  The envelope is a typical size;
    the plant can fly well beyond it, and then the estimator of the right
    set, which puts the state where the plant is, must not be taken for a
    wrong one.  On `paper` the T-S plant's pull-up to the commanded climb
    reaches 0.85 rad of alpha and 1.6 rad/s of q, eight times the
    envelope's limit; a gamma bias that the controller follows before the
    decision takes q to 0.4 rad/s.

    Parameters
    ----------
    sc : dict
        A checked scenario.
    designs : types.SimpleNamespace
        Its `design_case` result (the nominal controller).
    plant : control.NonlinearIOSystem, optional
        The case's plant, in deviations from the trim (the scenario's by
        default).

    Returns
    -------
    ndarray, shape (5,)
        Per state, in its units.

    Examples
    --------
    On `paper`, V, gamma and h keep the envelope's limit; alpha and q get
    twice the pull-up's 0.85 rad and 1.6 rad/s.

    >>> sc = hfv.load_scenario('paper')
    >>> limit = hfv.plausible_state(sc, hfv.design_case(sc))
    >>> np.round(limit, 2).tolist()
    [4000.0, 0.2, 40000.0, 1.71, 3.22]
    """
    if plant is None:
        plant = _plant_model(sc, designs.model, designs.info,
                             designs.structure)
    _, X, _ = _nominal_run(sc, designs, plant, sc['output_step'])
    return np.maximum(STATE_LIMIT * state_envelope(sc),
                      REACH_MARGIN * np.abs(X).max(axis=1))


def _plant_model(sc, model, info, structure):
    """The simulated plant, in the designs' deviation coordinates.

    ``fuzzy``: the design model itself, or with parameter uncertainty the
    T-S model of the perturbed winged cone linearised at the nominal
    operating points (the trim error then sits in its affine terms);
    ``nonlinear``: the winged cone about the nominal reference trim.
    """
    m, unc = sc['model'], sc['uncertainty']
    ts = sc['structure']['switch_time']
    if sc['plant'] == 'nonlinear':
        pars = dict(unc, switch_time=ts)
        if structure is None:
            pars['Ss'] = 0.0
        hfv = create_hfv_iosystem(m['aero'], m['thrust'], sensors=False,
                                  params=pars)
        return create_deviation_iosystem(hfv, info['x_ref'], info['u_ref'],
                                         name='hfv_plant')
    if not any(unc.values()):
        return model
    return fuzzy_plant(sc, info, structure, unc)


def design_key(sc: Scenario) -> str:
    """What of a scenario its designs depend on, as a canonical string.

    Scenarios with the same key share one design set (`design_case`):
    faults, noise seed, uncertainty and the plant change only the
    simulation.

    Parameters
    ----------
    sc : dict
        A checked scenario.

    Examples
    --------
    >>> sc = hfv.load_scenario('paper')
    >>> other = dict(sc, seed=7, faults=[])
    >>> hfv.design_key(sc) == hfv.design_key(other)
    True
    """
    diag = sc['diagnosis']
    # The thresholds from bounds, and the compensated residuals', count
    # the plant's model error (and it needs the commands of the nominal
    # run).
    erred = diag['thresholds'] == 'bounds' or diag['consistency']
    return json.dumps(dict(
        model=sc['model'], structure=sc['structure'],
        plant=sc['plant'] if erred else None,
        command=sc['command'] if erred else None,
        D=sc['disturbance']['D'], d_bound=abs(sc['disturbance']['amplitude']),
        d_omega=sc['disturbance']['omega'],
        noise=[sc['noise'][k] for k in ('gain', 'std', 'sample')],
        envelope=[sc['desired'], sc['initial']],
        diagnosis={k: diag[k] for k in _DESIGN_DIAGNOSIS}), sort_keys=True)


#: The diagnosis keys that change a design or its thresholds (the others
#: act at run time).
_DESIGN_DIAGNOSIS = ('decay', 'max_rate', 'estimator_decay', 'standby',
                     'thresholds', 'margin', 'false_alarm', 'fault_scale',
                     'fault_band', 'fault_ramp', 'hold', 'attenuation',
                     'pi_objective', 'pi_attenuation', 'evaluation', 'tau',
                     'estimator_decay_floor', 'estimator_max_rate',
                     'uncertainty_box', 'isolation_box', 'isolation_faults',
                     'adaptive_thresholds', 'mean_test', 'consistency',
                     'adaptation_bounds', 'kalman_intensities')


def design_case(
        sc: Scenario, solver: str = 'clarabel',
        progress: Callable[[str], object] | None = None,
        workers: int = 1) -> SimpleNamespace:
    """The IT2 T-S models and the method's design set of a scenario.

    Parameters
    ----------
    sc : dict
        A checked scenario (`load_scenario` or `parse_scenario`).
    solver : str, optional
    progress : callable, optional
        Called with a short message before each stage.
    workers : int, optional
        Processes for the faulty sets' designs (`design.method_designs`).

    Returns
    -------
    types.SimpleNamespace
        ``model`` (the estimators' and controller's T-S model), ``plain``
        (the residual generators' model, without nonlinear terms),
        ``info`` (operating points, sensors), ``method`` (the
        `design.MethodDesign`), ``key`` (`design_key`) and
        ``design_s`` (wall time).

    Raises
    ------
    design.InfeasibleDesignError
        When the nominal controller or the detection observer is
        infeasible (every other design is recorded, feasible or not).
    """
    say = progress or (lambda msg: None)
    start = time.perf_counter()
    kind = sc['structure']['kind']
    structure = None if kind == 'none' else kind
    ts = sc['structure']['switch_time']
    m = sc['model']
    say("IT2 T-S model of the winged cone")
    spec = dict(reference=tuple(m['reference']),
                points=[tuple(p) for p in m['points']], premise=m['premise'],
                structure=structure, switch_time=ts, aero=m['aero'],
                thrust=m['thrust'])
    model, info = hfv_fuzzy_model(curvature=m['curvature'] or None, **spec)
    # The residual generators run on the plain T-S model.  With the
    # curvature terms, Theorem 2's Lipschitz block triples ||H|| and the
    # +-10 % plant's alpha error (0.05 rad) then drives the h residual to
    # 7.6 m: false alarms.  The estimators need the accuracy, the
    # detector the robustness.
    plain = model if not m['curvature'] else hfv_fuzzy_model(
        operating=info, **spec)[0]
    D = np.array(sc['disturbance']['D'])
    act = 1.0 if structure is not None else 0.0
    acts = [0.0, 1.0] if structure is not None else [0.0]
    scale = SIGNAL_SCALE
    diag = sc['diagnosis']
    standby = diag['standby']
    # The adaptation bounds: several are designed together and ranked,
    # smallest first (a tie goes to the slower law, and a design that
    # stays below its bound ends the search); a single one is tried, with
    # estimator_max_rate, before the slower ones in turn (departure D42).
    first = diag['adaptation_bounds']
    slower = [b for b in GAMMA_LADDER if b < min(first)] \
        if diag['estimator_max_rate'] else []
    groups = [sorted(first + slower)] if len(first) > 1 else \
        [[b] for b in first + slower]
    kalman = _kalman_options(sc)
    pi_shape = dict(objective='disturbance', max_modulus=diag['max_rate']) \
        if diag['pi_objective'] == 'disturbance' else dict(
            attenuation=diag['pi_attenuation'] or None)
    # Residual generators: with attenuation, each also bounds its gain
    # from the disturbance to its residual, in units of the smallest
    # fault per sensor, and minimises it.
    residual = dict(decay=diag['decay'], active=act,
                    max_rate=diag['max_rate'], state_scale=scale,
                    output_scale=RESIDUAL_SCALE)
    bank_options = dict(residual)
    if diag['attenuation']:
        bank_options.update(disturbance=D,
                            residual_scale=diag['fault_scale'])
    # The paper's epsilon is sized for the paper's detector (Theorem 2
    # without the disturbance); with thresholds from bounds the detector
    # treats d as the bank does.
    detection_options = bank_options if diag['thresholds'] == 'bounds' \
        else residual
    md = design.method_designs(
        model, D, faults=2, detection_model=plain,
        nominal_options=dict(active=act),
        detection_options=detection_options, bank_options=bank_options,
        # Scaled coordinates first (unit-free rank verdicts); the model's
        # units where the scaled problem is numerically harder.  At each
        # decay every adaptation bound is designed and the one with the
        # smallest predicted error wins (departure D44).  With
        # estimator_max_rate, gains whose block would have a mode beyond
        # it are refused, and slower disturbance laws join the ranked
        # candidates, or follow a single bound in turn, before a slower
        # decay is tried (departure D42).
        estimator_options=[
            [dict(opts, decay=rate, gamma_bound=bound) for bound in group] +
            ([dict(opts, decay=rate, kalman=kf) for kf in kalman]
             if g == 0 else [])
            for rate in _decay_ladder(diag['estimator_decay'],
                                      diag['estimator_decay_floor'])
            for g, group in enumerate(groups)
            for opts in (
                dict(active=acts, output_scale=scale, state_scale=scale,
                     standby=standby, max_modulus=diag['estimator_max_rate'],
                     filter_tau=ESTIMATOR_TAU),
                dict(active=acts, output_scale=scale, standby=standby,
                     max_modulus=diag['estimator_max_rate'],
                     filter_tau=ESTIMATOR_TAU))],
        estimator_score=_estimation_score(sc, model),
        # The PI baseline: by default the smallest L2 gain from d-dot to
        # its disturbance error, every mode in the disk |s| <= max_rate
        # (departure D37); with 'gains', the smallest gains (and with
        # pi_attenuation > 0 that bound, weighted).
        # It follows Theorem 3's decay ladder, so a slow set has both.
        # With the objective 'disturbance', slower disks follow where the
        # baseline's predicted error, sensor noise included, is no better
        # than no estimate (its gains then pass more noise than they
        # remove disturbance); the smallest predicted error wins.
        pi_options=[variant for rate in _decay_ladder(
            diag['estimator_decay'], diag['estimator_decay_floor'])
            for variant in _pi_variants(pi_shape, diag['max_rate'], (
                dict(decay=rate, active=acts, output_scale=scale,
                     state_scale=scale, standby=standby),
                dict(decay=rate, active=acts, standby=standby)))],
        pi_score=_pi_score(sc, model),
        ftc_options=dict(active=act, state_scale=scale),
        analysis_options=dict(state_scale=scale, output_scale=scale,
                              band=tuple(diag['fault_band']), active=acts),
        labels=info['sensors'], solver=solver, progress=say, workers=workers)
    for key in ('theorem1', 'theorem2'):
        if not md.record[key]['feasible']:
            err = design.InfeasibleDesignError(
                f"the case study's {key}", 'infeasible',
                detail=md.record[key]['error'])
            err.record = md.record      # for the command line's record
            raise err
    say("thresholds of the residual generators")
    out = SimpleNamespace(model=model, plain=plain, info=info, method=md,
                          structure=structure, key=design_key(sc))
    out.thresholds = _thresholds(sc, out, D, acts)
    out.thresholds['consistency'] = _consistency(sc, out, acts)
    out.design_s = time.perf_counter() - start
    return out


def _estimation_score(sc, model):
    """How a Theorem 3 design of a faulty set is ranked among its
    alternatives (departure D44): the predicted RMS errors of its fault
    estimates, each over the smallest fault of interest of its sensor,
    and of its disturbance estimate over the disturbance's amplitude,
    combined as a root sum of squares (`design.estimator_error` with the
    scenario's disturbance and noise)."""
    dist, diag = sc['disturbance'], sc['diagnosis']
    amp = abs(float(dist['amplitude']))
    noise = np.abs(np.array(sc['noise']['gain'])) * sc['noise']['std']
    scale = np.asarray(diag['fault_scale'], float)

    def score(result, faulty):
        err = design.estimator_error(
            result, model, float(dist['omega']), amp, noise,
            sc['noise']['sample'], tau=ESTIMATOR_TAU)
        parts = [err['faults'] / scale[list(faulty)]]
        if amp > 0:
            parts.append(err['disturbance'] / amp)
        return float(np.sqrt(np.sum(np.concatenate(parts) ** 2)))
    return score


def _kalman_options(sc):
    """Theorem 3's Kalman first stages to rank beside the adaptation
    bounds (departure D47): one per ``diagnosis.kalman_intensities``, the
    sensors' noise raised to ``noise.floor``.  None (an empty list) where
    the scenario has no disturbance to weigh, a channel with neither
    noise nor floor, the curvature terms (a Lipschitz block) or standby
    gains, none of which the Kalman stage takes."""
    dist, diag = sc['disturbance'], sc['diagnosis']
    rate = (float(dist['amplitude']) * float(dist['omega'])) ** 2 / 2
    if not rate > 0 or diag['standby'] or sc['model']['curvature']:
        return []
    noise = np.maximum(np.abs(np.array(sc['noise']['gain'])) *
                       sc['noise']['std'], np.array(sc['noise']['floor']))
    if not np.all(noise > 0):
        return []           # a noise-free channel: no stationary filter
    return [dict(noise_std=noise, noise_sample=float(sc['noise']['sample']),
                 intensity=f * rate) for f in diag['kalman_intensities']]


def _pi_variants(shape, max_rate, bases):
    """The PI baseline's variants at one decay: each base (scaled
    coordinates, then the model's units) with `shape`; for the objective
    'disturbance' one ranked group that goes on to the slower disks of
    `PI_RADII`."""
    if shape.get('objective') != 'disturbance':
        return [dict(base, **shape) for base in bases]
    return [[dict(base, **dict(shape, max_modulus=float(r)))
             for r in PI_RADII * max_rate for base in bases]]


def _pi_score(sc, model):
    """How a PI baseline design is ranked among its alternatives: its
    predicted disturbance-estimate error (`design.estimator_error`, the
    scenario's disturbance and sensor noise) over the disturbance's RMS,
    1 being no better than no estimate."""
    dist = sc['disturbance']
    amp = abs(float(dist['amplitude']))
    noise = np.abs(np.array(sc['noise']['gain'])) * sc['noise']['std']

    def score(result, faulty):
        if not amp > 0:
            return 0.0
        err = design.estimator_error(
            result, model, float(dist['omega']), amp, noise,
            sc['noise']['sample'], tau=ESTIMATOR_TAU)
        return float(np.max(err['disturbance']) / (amp / np.sqrt(2)))
    return score


def _decay_ladder(rate, floor):
    """The decays tried for an estimator: `rate`, then down to `floor` by
    factors of sqrt(10) (a weakly observable set cannot meet a fast
    uniform rate; its estimator is then designed at the fastest one it
    can)."""
    if floor is None or floor >= rate:
        return [rate]
    k = int(np.ceil(2 * np.log10(rate / floor) - 1e-9))
    return [rate * 10 ** (-i / 2) for i in range(k)] + [floor]


def _thresholds(sc, designs, D, acts):
    """Detector and bank thresholds: from each residual's fault-free bound
    (``diagnosis.thresholds = 'bounds'``) or the paper's epsilon."""
    diag = sc['diagnosis']
    md, plain = designs.method, designs.plain
    if diag['thresholds'] == 'paper':
        return dict(detector=design.threshold(md.detection, diag['epsilon'],
                                              diag['beta']),
                    bank=diag['epsilon'], signatures=None,
                    response_times=None, bounds=None, mean=None)
    noise = np.abs(np.array(sc['noise']['gain'])) * sc['noise']['std']
    envelope = state_envelope(sc)
    options = dict(
        d_bound=abs(sc['disturbance']['amplitude']), state_bound=envelope,
        noise_std=noise, noise_sample=sc['noise']['sample'],
        evaluation=diag['evaluation'], tau=diag['tau'], active=acts,
        false_alarm=diag['false_alarm'], margin=diag['margin'])
    boxes = [diag['uncertainty_box'], diag['isolation_box']]
    if sc['plant'] == 'nonlinear' or any(boxes) or \
            designs.model.nonlinear_terms:
        # The plain T-S model's error against the simulated plant along
        # the nominal run, at every corner of the detector's box and of
        # the bank's (departure D35): the winged cone, or on the T-S
        # plant the perturbed model and its nonlinear terms.
        dt, (W_det, W_bank) = model_error_signals(
            sc, designs, boxes)
        det = design.residual_bound(md.detection, plain, D,
                                    model_error_signals=(dt, W_det),
                                    **options)
        own = {}
        if diag['isolation_faults'] is not None and \
                not diag['adaptive_thresholds']:
            # Each observer also along the runs with faults on the
            # sensors it ignores, which move the loop (departure D39).
            for o in md.bank or []:
                if o.isolable:
                    runs = fault_runs(sc, o.faulty, diag['isolation_faults'])
                    _, (W,) = model_error_signals(
                        sc, designs, [diag['isolation_box']], faults=runs)
                    own[o.faulty] = dict(model_error_signals=(
                        dt, np.concatenate([W_bank, W])))
        bank_options = dict(model_error_signals=(dt, W_bank),
                            observer_options=own)
        bank = md.residual_bounds(plain, D, **bank_options, **options)[1]
    else:
        bank_options = {}
        det, bank = md.residual_bounds(plain, D, **options)
    # The mean test's thresholds (D46): the same parts through the
    # low-pass of the signed residual.
    mean = md.residual_bounds(plain, D, **bank_options, **dict(
        options, evaluation='mean'))[1] if diag['mean_test'] else None
    nominal_bank, adaptive = bank, None
    if diag['adaptive_thresholds']:
        # The model error is bounded online instead (D40): the constant
        # part keeps the disturbance, the noise and the unobserved states;
        # the envelopes carry each observer's response to the error.  The
        # signatures stay scored against the thresholds along the nominal
        # run, which the online bound reaches there.
        bank = md.residual_bounds(plain, D, **options)[1]
        # The block holds the bound relative to the nominal run's
        # thresholds, a state of order one however far the vehicle goes.
        adaptive = dict(
            envelopes={o.faulty: design.error_envelope(o.result, plain,
                                                       active=acts)
                       for o in md.bank or [] if o.isolable},
            scales={k: b.threshold for k, b in nominal_bank.items()})
    # The bank's fault signature with numbers: how surely each observer
    # fires on the smallest fault of each sensor, of each kind of
    # interest (bias, sinusoid in the band, ramp), through the block's
    # own evaluation and firing rule.
    # And how long each takes to fire (the decision's latency).
    signatures, times = md.fault_signatures(
        plain, nominal_bank, diag['fault_scale'],
        band=tuple(diag['fault_band']),
        bias=True, ramp=diag['fault_ramp'], evaluation=diag['evaluation'],
        tau=diag['tau'], hold=diag['hold'], active=acts, times=True,
        mean_bounds=mean)
    return dict(detector=det, bank=bank, signatures=signatures,
                response_times=times, adaptive=adaptive, mean=mean,
                # With adaptive thresholds the bank's rows are their value
                # along the nominal run, with the constant part beside.
                bounds=dict(detector=det.to_dict(), bank={
                    design.set_name(k, md.labels): dict(
                        b.to_dict(), sensitivity=signatures[k].tolist(),
                        response_time=times[k].tolist(),
                        **({} if mean is None else dict(
                            mean_threshold=mean[k].threshold.tolist())),
                        **({} if adaptive is None else dict(
                            constant=bank[k].threshold.tolist())))
                    for k, b in nominal_bank.items()},
                    adaptive=adaptive is not None))


def _consistency(sc, designs, acts):
    """Thresholds of each estimator's compensated residual, from its
    fault-free bound (`design.innovation_bound`, departure D41), or None
    when ``diagnosis.consistency`` is off."""
    diag = sc['diagnosis']
    if not diag['consistency']:
        return None
    dist = sc['disturbance']
    options = dict(
        d_rate=abs(dist['amplitude'] * dist['omega']),
        noise_std=np.abs(np.array(sc['noise']['gain'])) * sc['noise']['std'],
        noise_sample=sc['noise']['sample'], active=acts,
        false_alarm=diag['false_alarm'], margin=diag['margin'])
    if sc['plant'] == 'nonlinear' or diag['uncertainty_box']:
        # The plain model's error along the nominal run at the corners of
        # the detector's box: the estimators carry the model's nonlinear
        # terms, so this counts them as error too (conservative there).
        dt, (W,) = model_error_signals(sc, designs,
                                       [diag['uncertainty_box']])
        options['model_error_signals'] = (dt, W)
    # A channel that the set's estimates explain exactly has a bound of
    # zero: a floor of 1e-3 of each signal's envelope keeps rounding from
    # withdrawing a right set (a relative tolerance, unit-free).
    floor = 1e-3 * state_envelope(sc)
    return {key: np.maximum(design.innovation_bound(
        est, designs.model, tau=ESTIMATOR_TAU, **options).threshold, floor)
        for key, est in designs.method.estimators.items() if est is not None}


def build_case(sc: Scenario, solver: str = 'clarabel',
               progress: Callable[[str], object] | None = None,
               designs: SimpleNamespace | None = None,
               faultfree: bool = False, workers: int = 1) -> SimpleNamespace:
    """Model, designs and both loops of a scenario.

    Parameters
    ----------
    sc : dict
        A checked scenario (`load_scenario` or `parse_scenario`).
    solver : str, optional
    progress : callable, optional
        Called with a short message before each stage.
    designs : types.SimpleNamespace, optional
        A `design_case` result for a scenario with the same `design_key`
        (a campaign solves it once for all its cases); solved here when
        absent.
    faultfree : bool, optional
        Also build the fault-tolerant loop without the faults
        (``loops['faultfree']``): the tracking a fault-free run of the
        same scenario (noise, disturbance, uncertainty) achieves.
    workers : int, optional
        Processes for the designs when they are solved here
        (`design_case`).

    Returns
    -------
    types.SimpleNamespace
        ``model``, ``info``, ``designs`` (record per design), ``method``
        (the `design.MethodDesign`), ``loops`` (``nominal``, ``ftc`` and
        with `faultfree` ``faultfree``),
        ``X0``, ``bank``, ``faulty_sets``, ``sensors``.

    Examples
    --------
    >>> case = hfv.build_case(hfv.load_scenario('paper'))
    >>> case.designs['theorem1']['feasible'], len(case.faulty_sets)
    (True, 10)
    """
    if designs is None:
        designs = design_case(sc, solver, progress, workers)
    elif designs.key != design_key(sc):
        raise ValueError("'designs' were solved for a scenario with another "
                         "model, structure, disturbance direction or "
                         "observer options")
    model, plain, info, md = designs.model, designs.plain, designs.info, \
        designs.method
    structure = designs.structure
    plant_model = _plant_model(sc, model, info, structure)
    sensors = info['sensors']
    D = np.array(sc['disturbance']['D'])
    diag = sc['diagnosis']
    standby = diag['standby']
    bank = md.bank
    # The estimators' plausibility (departure D36).
    limits = dict(state_limit=diag['state_limit'] or
                  plausible_state(sc, designs, plant_model).tolist(),
                  fault_limit=diag['fault_limit'],
                  disturbance_limit=diag['disturbance_limit'])

    faults = {}
    for f in sc['faults']:
        kw = {k: f[k] for k in ('omega', 'phase', 'tau', 'period', 'duty',
                                'end') if k in f}
        faults.setdefault(f['sensor'], []).append(
            SensorFault(f['kind'], f['onset'], f['magnitude'], **kw))
    dist = sc['disturbance']

    def d(t):
        return dist['amplitude'] * np.sin(dist['omega'] * t + dist['phase'])
    yd = np.array(sc['desired'])
    gate = 'det_latch' if standby else None
    adaptive = None
    if designs.thresholds.get('adaptive'):
        parts = designs.thresholds['adaptive']
        adaptive = AdaptiveThreshold(
            parts['envelopes'], model_error_size(
                sc, designs, [o.faulty for o in bank if o.isolable],
                diag['isolation_faults'], box=diag['isolation_box']),
            margin=diag['margin'],
            scales=parts['scales'])
    loops = {}
    kinds = [('nominal', False, faults), ('ftc', True, faults)]
    if faultfree:
        kinds.append(('faultfree', True, {}))
    for kind, tolerant, these in kinds:
        blocks = dict(
            plant=create_plant_iosystem(plant_model, D=D, sensors=sensors),
            sensors=create_sensor_iosystem(
                sensors, these, noise_gain=np.array(sc['noise']['gain'])),
            disturbance=create_disturbance_iosystem(d),
            reference=create_reference_iosystem(
                yd, [f"yd_{s}" for s in sensors], tau=sc['command']['tau'],
                start=sc['initial']),
            detector=create_detection_iosystem(
                plain, md.detection, designs.thresholds['detector'],
                diag['evaluation'], diag['tau'], premise='measurement'),
            isolation=create_isolation_iosystem(
                plain, bank, designs.thresholds['bank'],
                evaluation=diag['evaluation'], tau=diag['tau'],
                hold=diag['hold'], settle=diag['settle'],
                premise='measurement', enable='det_latch',
                signatures=designs.thresholds['signatures'],
                response_times=designs.thresholds['response_times']
                if diag['latency'] else None, adaptive=adaptive,
                mean_thresholds=designs.thresholds['mean']),
            estimator=create_augmented_observer_iosystem(
                model, md.estimators, tau=ESTIMATOR_TAU, select='iso_set',
                sensors=sensors, premise='measurement', standby=gate,
                consistency=designs.thresholds['consistency'],
                consistency_hold=diag['hold'],
                consistency_fallback=diag['consistency_fallback'],
                handover=diag['handover'], **limits),
            pi_observer=create_pi_observer_iosystem(
                model, md.pi_observers, select='iso_set', sensors=sensors,
                premise='measurement', standby=gate, **limits),
            controller=create_fuzzy_controller_iosystem(
                model, md.nominal, ftc=tolerant, D=D, **(dict(
                    compensation=[f"est_comp_{s}" for s in sensors],
                    disturbance='est_comp_dhat')
                    if tolerant and diag['handover'] else {})))
        loops[kind] = create_ftc_loop(**blocks)
    yd0 = loops['ftc'].blocks['reference'].output(0.0, [], [])
    X0 = initial_state(loops['ftc'], np.array(sc['initial']), yd0)
    return SimpleNamespace(
        model=model, info=info, designs=md.record, method=md, loops=loops,
        thresholds=designs.thresholds['bounds'],
        X0=X0, bank=bank, faulty_sets=loops['ftc'].blocks[
            'isolation'].faulty_sets, sensors=sensors, disturbance=d,
        faults=faults, scenario=sc)


def bank_table(block: Any, sensors: list[str]) -> dict[str, Any]:
    """Which faulty sets the case's bank isolates, from its signature.

    `ftc.bank_isolability` on the isolation block's own signature, for the
    smallest faults of interest, all starting at once, as JSON.

    Parameters
    ----------
    block : control.NonlinearIOSystem
        The case's isolation block.
    sensors : list of str

    Returns
    -------
    dict or None
        Set name (``'V&h'``) -> ``isolable``, ``decided`` (the sensors the
        decision names), ``status``, ``rival`` (the nearest other set
        that explains the same firing, None when there is none) and
        ``gap`` (how much more the quiet observers contradict it, in
        observers' worth; None when there is no rival or it is smaller,
        which wins by size).  None for a bank without a signature (the
        paper's thresholds).

    Examples
    --------
    >>> case = hfv.build_case(hfv.load_scenario('paper'))
    >>> table = hfv.casestudy.bank_table(case.loops['ftc'].blocks[
    ...     'isolation'], case.sensors)
    >>> table['V&h']['isolable'], sum(v['isolable'] for v in table.values())
    (True, 14)
    """
    info = block_info(block).sampled
    if info['expected'] is None:
        return None
    iso = bank_isolability(info['kept'], info['nfaults'], info['expected'],
                           info['times'], hold=info['hold'],
                           settle=info['settle'], margin=info['margin'])

    def names(key):
        return None if key is None else [sensors[j] for j in key]
    return {design.set_name(key, sensors): dict(
        isolable=v['isolable'], decided=names(v['decided']),
        status=v['status'], rival=names(v['rival']),
        gap=v['gap'] if np.isfinite(v['gap']) else None)
        for key, v in iso.items()}


def signature_prediction(block: Any, faults: dict[str, list],
                         sensors: list[str], sc: Scenario
                         ) -> dict[str, Any] | None:
    """What the isolation bank's signature predicts for a case's faults.

    Each fault's size is taken in multiples of the smallest fault of its
    sensor that the signature is for (``diagnosis.fault_scale``; a ramp by
    what it reaches in ``diagnosis.fault_ramp`` seconds, a stuck sensor as
    the smallest fault), and `ftc.signature_decision` replays the block's
    decision on the firing that the signature predicts.

    Parameters
    ----------
    block : control.NonlinearIOSystem
        The case's isolation block (`ftc.create_isolation_iosystem`).
    faults : dict
        Sensor name -> its `ftc.SensorFault` list.
    sensors : list of str
    sc : dict
        The checked scenario.

    Returns
    -------
    dict or None
        ``sensors`` (the predicted final set), ``status``, ``timeline``
        (``[{time, sensors}]``) and ``isolable`` (the prediction is the
        faulty set); None for a fault-free case, and for a bank without
        a signature (the paper's thresholds, ``diagnosis.thresholds =
        'paper'``).

    Examples
    --------
    >>> sc = hfv.load_scenario('paper')
    >>> case = hfv.build_case(sc)
    >>> pred = hfv.casestudy.signature_prediction(
    ...     case.loops['ftc'].blocks['isolation'], case.faults,
    ...     case.sensors, sc)
    >>> pred['sensors'], pred['isolable']
    (['V', 'h'], True)
    """
    info = block_info(block).sampled
    if not faults or info['expected'] is None:
        return None
    scale = sc['diagnosis']['fault_scale']
    ramp = sc['diagnosis']['fault_ramp']
    spec = {}
    for s, items in faults.items():
        j = sensors.index(s)
        size = max(abs(f.magnitude) * (ramp if f.kind == 'ramp' else 1.0)
                   / scale[j] if f.kind != 'stuck' else 1.0 for f in items)
        spec[j] = (min(f.onset for f in items), size)
    named, status, timeline = signature_decision(
        info['kept'], info['nfaults'], spec, info['expected'],
        info['times'], hold=info['hold'], settle=info['settle'],
        margin=info['margin'], refine=info['refine'])
    names = [sensors[j] for j in named]
    return dict(sensors=names, status=status,
                timeline=[dict(time=t, sensors=[sensors[j] for j in named_])
                          for t, named_ in timeline],
                isolable=set(names) == set(faults))


def missed_reasons(evidence: dict[str, dict[str, Any]],
                   decided: list[str] | None, status: str) -> dict[str, str]:
    """Why each faulty sensor is missing from the final set.

    Parameters
    ----------
    evidence : dict
        `ftc.isolation_evidence` of the faulty sensors.
    decided : list of str or None
        The final set.
    status : str
        The bank's final status (`ftc.isolation.STATUS`).

    Returns
    -------
    dict
        Per faulty sensor left out: ``'no witness'`` (every observer that
        uses it had fired before its onset), ``'not seen'`` (none of them
        fired after it), and where one did, ``'ambiguous'`` (another set
        explains the firing as well), ``'confirming'`` (the decision
        waits for slower observers) or ``'overruled'`` (a set without it
        was decided: its other sensors explain the firing, or quiet
        observers that should have fired rule the sensor out).

    Examples
    --------
    >>> ev = {'V': dict(witnesses=['h'], fired=[]),
    ...       'h': dict(witnesses=['V'], fired=[dict(observer='V', time=2.0)])}
    >>> hfv.casestudy.missed_reasons(ev, None, 'ambiguous')
    {'V': 'not seen', 'h': 'ambiguous'}
    >>> hfv.casestudy.missed_reasons(ev, ['h'], 'decided')
    {'V': 'not seen'}
    """
    seen = {'ambiguous': 'ambiguous', 'confirming': 'confirming'}.get(
        status, 'overruled')
    return {s: 'no witness' if not ev['witnesses'] else
            'not seen' if not ev['fired'] else seen
            for s, ev in evidence.items() if s not in (decided or [])}


def _withdrawn(resp, sensors):
    """``[{time, sensors}]``: each time the estimator's trust reached 0,
    with the set then decided (D41)."""
    trust = signal(resp, 'est_trust')
    code = np.rint(signal(resp, 'iso_set')).astype(int)
    out = []
    gone = (trust <= 0.0) & np.append(True, trust[:-1] > 0.0)
    for k in np.flatnonzero(gone):
        out.append(dict(time=float(resp.time[k]), sensors=[
            s for j, s in enumerate(sensors) if code[k] >> j & 1]))
    return out


def _rms(d, time, after):
    """RMS of the disturbance d(t) over the samples at t >= `after`."""
    t = np.asarray(time)
    return float(np.sqrt(np.mean(np.asarray(d(t[t >= after])) ** 2)))


def _pi_error_gains(case, sc, decided):
    """The PI baseline's designed error gain ``|e_d / d|`` at the
    disturbance's frequency, per faulty set (`design.disturbance_error_gain`,
    the largest over the rules and activations; None without a design),
    and its predicted disturbance error with the sensor noise, over the
    disturbance's RMS (`_pi_score`; 1: no better than no estimate)."""
    omega = abs(sc['disturbance']['omega'])
    if not omega > 0:
        return None         # a constant: integral action leaves no error
    sets, predicted = {}, {}
    score = _pi_score(sc, case.model)
    for key, res in case.method.pi_observers.items():
        tag = design.set_name(key, case.sensors)
        sets[tag] = None if res is None else float(np.max(
            design.disturbance_error_gain(res, omega)))
        value = None if res is None else score(res, key)
        predicted[tag] = value if value is not None and np.isfinite(
            value) else None
    tag = design.set_name(decided, case.sensors) if decided else None
    return dict(omega=omega, sets=sets, decided=sets.get(tag),
                predicted=predicted, predicted_decided=predicted.get(tag))


def accuracy_case(sc: Scenario, model: Any, sensors: list[str],
                  sets: list[tuple[int, ...]]) -> dict[str, Any]:
    """Lower bounds on the fault estimates' error, per faulty set
    (`design.estimation_bounds`, a Cramer-Rao bound for bias faults).

    Each set's biases are estimated from the sensors sampled at the
    noise's sample time, with the noise of the scenario raised to
    ``noise.floor`` where it is smaller (gamma, alpha and q have none in
    ``paper``), the state unknown, and the disturbance on its known
    direction D an unknown constant plus a sinusoid of the scenario's
    frequency with unknown amplitude and phase; least favourable over the
    rules and structure activations of `model`, in the SIGNAL_SCALE
    coordinates.  Three windows, all with the faults from the first onset
    t1 of the scenario's faults:

    * ``at_delay``: the samples of the METRICS_DELAY (5 s) after the
      onset, the state unknown at the onset: what the set's observability
      allows when the fault estimate starts to be scored;
    * ``from_onset``: from the onset to the final time, the RMS over the
      scored span (from onset + 5 s) of the bound of an estimate at each
      time from the samples since the onset up to it; ``relative``: it
      over ``diagnosis.fault_scale``.  An estimator that carries its state
      estimate across the onset can beat it (the paper's V estimate
      does);
    * ``history``: the same span, with the fault-free samples from 0 to
      the onset too: the lower bound for any estimator of the run (under
      the frozen models and the disturbance's form), the number to set
      beside the fault RMSE.

    Parameters
    ----------
    sc : dict
        A checked scenario.
    model : IT2TSSystem
        The estimators' T-S model.
    sensors : list of str
        Output names.
    sets : list of tuple of int
        The faulty sets.

    Returns
    -------
    dict
        ``sets`` (set name -> ``estimable``, ``conditioning``,
        ``at_delay``, ``from_onset``, ``history``, ``relative`` and
        ``floor_share`` per sensor; None for a bound that is infinite; and
        with a sinusoidal disturbance ``reach`` and ``reach_relative``,
        `design.estimation_reach`: the error of the best stationary
        filter of faults of unknown shape, and it over the fault scale),
        ``truth`` (the scenario's faulty set with each fault's own onset:
        ``set``, ``from_onset``, ``history``, or None) and ``options``.
    """
    noise = np.abs(np.array(sc['noise']['gain'])) * sc['noise']['std']
    D = np.array(sc['disturbance']['D'], dtype=float)
    omega = abs(sc['disturbance']['omega'])
    modes = (0.0, omega) if omega > 0 else (0.0,)
    acts = [0.0, 1.0] if sc['structure']['kind'] != 'none' else [0.0]
    scale = sc['diagnosis']['fault_scale']
    common = dict(
        noise_std=noise, sample_time=sc['noise']['sample'],
        disturbance=D if np.any(D) else None, disturbance_modes=modes,
        noise_floor=sc['noise']['floor'], state_scale=SIGNAL_SCALE,
        output_scale=SIGNAL_SCALE, active=acts, labels=sensors)
    onsets: dict[str, float] = {}
    amp: dict[str, float] = {}
    for f in sc['faults']:
        s = f['sensor']
        onsets[s] = min(onsets.get(s, np.inf), f['onset'])
        amp[s] = max(amp.get(s, 0.0), abs(f['magnitude']))
    tf = sc['final_time']
    Ts = sc['noise']['sample']

    def fin(d):
        return None if d is None else {
            k: (float(v) if np.isfinite(v) else None) for k, v in d.items()}
    first = design.estimation_bounds(model, sets, window=METRICS_DELAY,
                                     amplitude=scale, **common)
    run = hist = {}
    if onsets:
        t1 = min(onsets.values())
        run = design.estimation_bounds(
            model, sets, window=tf - t1,
            scored_from=min(METRICS_DELAY, tf - t1 - Ts), amplitude=scale,
            **common)
        hist = design.estimation_bounds(
            model, sets, window=tf, onset=t1,
            scored_from=min(t1 + METRICS_DELAY, tf - Ts), **common)
    table = {}
    amp_d = abs(float(sc['disturbance']['amplitude']))
    for c in sets:
        a, b, h = first[c], run.get(c), hist.get(c)
        table[a.name] = dict(
            estimable=a.estimable, conditioning=a.conditioning,
            at_delay=fin(a.bound),
            from_onset=fin(b.scored) if b else None,
            history=fin(h.scored) if h else None,
            relative=fin(b.relative_scored) if b else None,
            floor_share=fin((b or a).floor_share))
        if omega > 0 and amp_d > 0 and np.any(D):
            # What the best stationary filter reaches on faults of unknown
            # shape (D47): the fair reference for Theorem 3, which makes
            # no assumption on them either.
            r = _reach(model, c, D, omega, amp_d, noise, Ts,
                       noise_floor=sc['noise']['floor'], scale=scale,
                       state_scale=SIGNAL_SCALE, active=acts,
                       labels=sensors)
            table[a.name].update(reach=fin(r.error),
                                 reach_relative=fin(r.relative))
    truth = None
    key = tuple(sorted(sensors.index(s) for s in onsets))
    if onsets and len(key) <= max((len(c) for c in sets), default=0):
        t1 = min(onsets.values())
        rel = {s: t - t1 for s, t in onsets.items()}
        b = design.estimation_bound(
            model, key, window=tf - t1, onset=rel,
            scored_from={s: min(t + METRICS_DELAY, tf - t1 - Ts)
                         for s, t in rel.items()}, **common)
        h = design.estimation_bound(
            model, key, window=tf, onset=onsets,
            scored_from={s: min(t + METRICS_DELAY, tf - Ts)
                         for s, t in onsets.items()}, **common)
        truth = dict(set=b.name, estimable=b.estimable,
                     conditioning=b.conditioning, from_onset=fin(b.scored),
                     history=fin(h.scored), amplitude=amp)
    eff = first[sets[0]].noise if sets else list(noise)
    return dict(sets=table, truth=truth, options=dict(
        fault='bias on each sensor of the set, from its onset',
        state='unknown at the window start',
        disturbance=f"unknown constant and sinusoid of {omega:g} rad/s on D"
        if np.any(D) else 'none', sample_time=Ts, noise=eff,
        noise_floor=list(sc['noise']['floor']),
        floored=first[sets[0]].floored if sets else [],
        onset=min(onsets.values()) if onsets else None,
        delay=METRICS_DELAY, final_time=tf, active=acts,
        scale=SIGNAL_SCALE.tolist(), fault_scale=list(scale)))


def _located(resp, block, sensors, execution):
    """Sensor -> ``[{observer, time}]``: when each observer that keeps the
    sensor first had that sensor's own channel over its threshold
    (`ftc.bank_channels`), in order; a fault enters its sensor's channel
    at once and the others through the dynamics, so these times locate
    faults among the kept sensors.  Only the first crossing is kept: an
    observer already over on a channel tells nothing of a later fault
    there.  None where the channels cannot be read back: the paper's
    single threshold, adaptive thresholds, and the sampled execution
    (its thresholds are floored for the sampling, D33, not the block's)."""
    if execution == 'discrete':
        return None
    try:
        ratios = bank_channels(resp, block)
    except ValueError:
        return None
    t = np.asarray(resp.time, dtype=float)
    out = {s: [] for s in sensors}
    for m, ignored in enumerate(block.faulty_sets):
        who = design.set_name(ignored, sensors)
        for j, s in enumerate(sensors):
            over = np.flatnonzero(ratios[m, j] > 1.0)
            if j not in ignored and over.size:
                out[s].append(dict(observer=who, time=float(t[over[0]])))
    return {s: sorted(v, key=lambda e: e['time']) for s, v in out.items()}


#: `design.estimation_reach` results by a digest of their arguments: the
#: reach depends on the model, the disturbance and the noise, not on the
#: faults, so the cases of a campaign worker (and the runs of one test
#: module) that share them share one search (15 sets x 25 intensities x
#: the frozen rules: about 4 s on `paper`).
_REACHES: dict[str, Any] = {}


def _reach(model, faulty, D, omega, amplitude, noise, Ts, *, active,
           **options):
    """`design.estimation_reach`, remembered by its arguments' digest (the
    result is shared: callers read it and do not change it)."""
    h = hashlib.sha1()
    for s in active:
        v = design.vertices(model, active=s)
        h.update(json.dumps(list(v.names)).encode())
        for a, c in zip(v.A, v.C):
            for mat in (a, c):
                mat = np.ascontiguousarray(mat, dtype=float)
                h.update(repr(mat.shape).encode() + mat.tobytes())
    h.update(json.dumps(
        [list(faulty), D, omega, amplitude, noise, Ts, list(active),
         sorted(options.items())],
        default=lambda x: np.asarray(x, dtype=float).tolist()).encode())
    key = h.hexdigest()
    if key not in _REACHES:
        if len(_REACHES) >= 256:
            _REACHES.clear()
        _REACHES[key] = design.estimation_reach(
            model, faulty, D, omega, amplitude, noise, Ts, active=active,
            **options)
    return _REACHES[key]


def run_case(sc: Scenario, solver: str = 'clarabel',
             progress: Callable[[str], object] | None = None,
             designs: SimpleNamespace | None = None,
             faultfree: bool = True, execution: str = 'continuous',
             sample_time: float = 1e-3, workers: int = 1
             ) -> tuple[dict[str, Any], SimpleNamespace]:
    """Design, simulate and measure a scenario.

    Parameters
    ----------
    sc : dict
        A checked scenario.
    solver : str, optional
    progress : callable, optional
    designs : types.SimpleNamespace, optional
        A `design_case` result to reuse (see `build_case`); its design
        time is then not counted in ``timing.design_s``.
    faultfree : bool, optional
        Also simulate the fault-tolerant loop without the faults: the
        results then give its tracking (``tracking.faultfree``), the
        floor that FTC is judged against, and whether it raised an alarm
        (``detection.faultfree_alarm``).  Skipped (and None) for a
        fault-free scenario, where it is the FTC run itself.
    execution : {'continuous', 'discrete'}, optional
        Simulate the loops with the integrator (`ftc.simulate`, fused), or
        with the diagnosis and control blocks sampled at `sample_time`
        (`ftc.simulate_sampled`, thresholds floored for the sampling by
        `ftc.calibrate_thresholds`; departure D33).  ``results['execution']``
        records the choice.
    sample_time : float, optional
        Ts of the discrete execution (s).
    workers : int, optional
        Processes (forked) for the designs and for the loops' simulations
        side by side; the results are those of a serial run.

    Returns
    -------
    results : dict
        The main job's ``results.json`` content.
    case : types.SimpleNamespace
        `build_case` output plus ``responses`` (``nominal``, ``ftc``).
    """
    say = progress or (lambda msg: None)
    if execution not in ('continuous', 'discrete'):
        raise ValueError(f"'execution' must be 'continuous' or 'discrete', "
                         f"got {execution!r}")
    if execution == 'discrete' and sc['diagnosis']['consistency']:
        raise ValueError("'execution' = 'discrete' does not run "
                         "'diagnosis.consistency' (the continuous "
                         "execution does)")
    if execution == 'discrete' and sc['diagnosis']['handover']:
        raise ValueError("'execution' = 'discrete' does not run "
                         "'diagnosis.handover' (the continuous "
                         "execution does)")
    if execution == 'discrete' and sc['diagnosis']['adaptive_thresholds']:
        raise ValueError("'execution' = 'discrete' does not run "
                         "diagnosis.adaptive_thresholds (the continuous "
                         "execution does)")
    t0 = time.perf_counter()
    reused = designs is not None
    faultfree = bool(faultfree and sc['faults'])
    case = build_case(sc, solver, progress, designs, faultfree=faultfree,
                      workers=workers)
    t_design = 0.0 if reused else time.perf_counter() - t0
    T = np.arange(0.0, sc['final_time'] + sc['output_step'] / 2,
                  sc['output_step'])
    # Noise held on its own sample grid: between samples it is linear, so
    # the integrator only meets a kink at each noise sample.
    tw, w = noise_signal(T, 1, sc['noise']['std'], sc['seed'],
                         dt=sc['noise']['sample'])
    W = np.interp(T, tw, w[0])[None, :]
    params = {'switch_time': sc['structure']['switch_time']}
    t1 = time.perf_counter()
    # Independent chains, side by side with `workers`: the fault-free loop
    # runs the FTC loop's stack (same blocks), so it follows that loop.
    chains = [[k] for k in case.loops] if execution == 'continuous' else \
        [['nominal'], [k for k in case.loops if k != 'nominal']]

    def simulated(i):
        """The responses of a chain, its stacks and the unstable rules."""
        responses, stacks, unstable = {}, {}, set()
        for kind in chains[i]:
            say(f"simulating the {kind} loop")
            loop = case.loops[kind]
            if execution == 'continuous':
                responses[kind] = simulate(loop, T, case.X0, U=W,
                                           params=params, method='fused',
                                           **integration_options(sc))
                continue
            stack = stacks.get('ftc') if kind == 'faultfree' else None
            if stack is None:
                with warnings.catch_warnings(record=True) as caught:
                    # A rule unstable in a block's own law is inherited,
                    # not refused; the results list it.
                    warnings.simplefilter('always', UnstableRuleWarning)
                    stack = sample_stack(loop, sample_time, params)
                unstable.update(
                    str(w.message) for w in caught
                    if issubclass(w.category, UnstableRuleWarning))
                stack = calibrate_thresholds(stack, loop, T, case.X0, U=W,
                                             params=params)
            stacks[kind] = stack
            responses[kind] = simulate_sampled(loop, T, case.X0, U=W,
                                               params=params, stack=stack)
        return responses, stacks, unstable
    responses, stacks, unstable = {}, {}, set()
    for r, st, un in forked_map(simulated, len(chains), workers):
        responses.update(r)
        stacks.update(st)
        unstable |= un
    case.responses = {kind: responses[kind] for kind in case.loops}
    t_sim = time.perf_counter() - t1
    case.stacks = stacks
    resp = case.responses['ftc']
    first = min((f['onset'] for f in sc['faults']), default=np.inf)
    iso_set, iso_t = isolation_decision(resp, case.sensors)
    timeline = isolation_timeline(resp, case.sensors)
    status = STATUS[int(round(signal(resp, 'iso_status')[-1]))]
    onsets = {}
    for f in sc['faults']:
        onsets[f['sensor']] = min(onsets.get(f['sensor'], np.inf),
                                  f['onset'])
    # A sensor named before its own fault exists is named for a wrong
    # reason, even when the final set is right.
    early = sorted({s for entry in timeline for s in entry['sensors']
                    if entry['time'] < onsets.get(s, np.inf)})
    decided = tuple(sorted(case.sensors.index(s) for s in iso_set or []))
    evidence = isolation_evidence(resp, case.faulty_sets, case.sensors,
                                  onsets)
    missed = missed_reasons(evidence, iso_set, status)
    predicted = signature_prediction(case.loops['ftc'].blocks['isolation'],
                                     case.faults, case.sensors, sc)
    truth = {}
    for s, items in case.faults.items():
        truth[s] = (lambda t, items=items: np.array(
            [sum(f.value(tk, 0.0) for f in items) for tk in np.atleast_1d(t)]))
    fault_rmse = {}
    for s, fn in truth.items():
        onset = min(f.onset for f in case.faults[s])
        fault_rmse[s] = rmse(resp, f"est_xfw_{s}", fn, after=onset + 5.0)
    after = sc['final_time'] - 20.0
    yd = sc['desired']
    tracking = {kind: {f"{s}_rmse": rmse(case.responses[kind], f"y_{s}",
                                         yd[case.sensors.index(s)],
                                         after=after) for s in ('V', 'h')}
                for kind in case.responses}
    settle = first + 5.0 if np.isfinite(first) else 0.0
    record = dict(case.designs)
    tag = design.set_name(decided, case.sensors) if decided else None
    # The FTC conditions of the set that was decided (the record keeps
    # every set's as ftc[<set>]).
    record['ftc'] = dict(record.get(f"ftc[{tag}]", dict(
        feasible=False, margin=None, solve_time_s=0.0,
        error="no FTC design for the decided set" if tag else
        "nothing was decided")), decided=tag)
    pi_available = bool(decided) and \
        case.method.pi_observers.get(decided) is not None
    pi_gain = _pi_error_gains(case, sc, decided)
    alarm = alarm_time(resp)
    # The achievable accuracy of every candidate set (a Cramer-Rao bound,
    # beside the measured fault RMSE).
    t2 = time.perf_counter()
    acc = accuracy_case(sc, case.model, case.sensors,
                        list(case.method.analysis.estimable))
    t_bound = time.perf_counter() - t2
    truth = acc['truth'] or {}
    results = dict(
        scenario=sc['name'], plant=sc['plant'], seed=sc['seed'],
        design=record,
        detection=dict(alarm_time=alarm,
                       false_alarms=false_alarms(resp, first),
                       faultfree_alarm=alarm_time(
                           case.responses['faultfree'])
                       if faultfree else None,
                       delay=alarm - first if alarm is not None and
                       np.isfinite(first) and alarm >= first else None),
        isolation=dict(sensors=iso_set, decision_time=iso_t,
                       timeline=timeline, status=status,
                       named_before_onset=early,
                       evidence=evidence, missed=missed,
                       signature=predicted,
                       located=_located(resp, case.loops['ftc'].blocks[
                           'isolation'], case.sensors, execution),
                       isolable=len(case.bank.isolable) ==
                       len(case.bank.observers)),
        thresholds=case.thresholds,
        analysis=dict(case.method.analysis.to_dict(),
                      bound=dict(sets=acc['sets'], options=acc['options']),
                      bank=bank_table(case.loops['ftc'].blocks['isolation'],
                                      case.sensors)),
        estimation=dict(
            fault_rmse=fault_rmse,
            # The lower bound on it (sensor units; accuracy_case): with the
            # fault-free samples before the onset, and from the first onset
            # alone, the state unknown there (None: not estimable).
            bound=truth.get('history'),
            bound_from_onset=truth.get('from_onset'),
            bound_set=truth.get('set'),
            disturbance_rmse=rmse(resp, 'est_dhat', case.disturbance,
                                  after=settle),
            # No PI design for the decided set: no number to compare.
            disturbance_rmse_pi=rmse(resp, 'pi_dhat', case.disturbance,
                                     after=settle)
            if pi_available else None,
            # What both RMSEs compare with: the disturbance's own RMS over
            # the same window (an estimate of zero has this error).
            disturbance_rms=_rms(case.disturbance, resp.time, settle),
            pi_error_gain=pi_gain,
            # The decided sets whose compensation was withdrawn, and when
            # (their compensated residual disagreed; D41; None: no check).
            withdrawn=_withdrawn(resp, case.sensors)
            if sc['diagnosis']['consistency'] else None),
        tracking=tracking,
        timing=dict(design_s=t_design, simulation_s=t_sim,
                    accuracy_s=t_bound),
        execution=dict(mode=execution, sample_time=sample_time
                       if execution == 'discrete' else None,
                       unstable_rules=sorted(unstable)))
    return results, case
