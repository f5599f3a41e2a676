"""Scenario files: what a case-study run simulates, in TOML.

A scenario states the plant (``fuzzy``: the IT2 T-S model as the paper
simulates; ``nonlinear``: the winged-cone model), the final time and
output step, the seed, the fuzzy model's construction, initial and desired
states (deviations from the reference trim), sensor faults, the input
disturbance, the output noise (with ``noise.floor``, the noise the
accuracy bound assumes at least on each sensor), the variable-structure
switch, parameter uncertainties, the residual evaluation and its
thresholds (``diagnosis.thresholds = "bounds"``: a threshold per observer
and sensor from its fault-free bound, with ``margin`` and
``false_alarm``; ``"paper"``: the
paper's epsilon on residual norms, with the paper's detector), the
observers' decay rates and whether the residual generators decouple or
attenuate the disturbance (``diagnosis.attenuation``, weighted by
``diagnosis.fault_scale``), the parameter boxes whose model error the
thresholds count (``diagnosis.uncertainty_box``
for the detector, ``diagnosis.isolation_box`` for the bank), the largest
faults a bank observer must stay quiet under on the sensors it ignores
(``diagnosis.isolation_faults``), the bank's mean test beside its
evaluation (``diagnosis.mean_test``: each channel's signed low-pass
against its own bound, departure D46), the estimators' candidate
first stages (``diagnosis.adaptation_bounds`` for Theorem 3's LMI one,
``diagnosis.kalman_intensities`` for a Kalman filter's gains, D44 and
D47, ranked by their predicted error),
an optional command filter (``command.tau``: 0 gives the paper's step
commands) and the integrator (``integration.rtol``,
``integration.atol``, and ``integration.method``: RK45, or the implicit
BDF or Radau for a stiff loop, see `ftc.simulate`).  The package ships ``paper`` (section 4 of the
paper), ``nonlinear`` (the same on the nonlinear winged cone) and
``uncertain`` (fault-free, +-10 % parameter uncertainty);
`load_scenario` takes a shipped name or a path.

Every key is checked against the schema below: an unknown key, a wrong
type, a fault on an unknown sensor or a negative time raises
`ScenarioError`, a `ValueError` whose one-line message names the key.
The semantics are checked too, so that `check` refuses what `run` could
not do: times inside the run and its metrics window, fault parameters
that belong to the fault's kind, the model's points inside the vehicle's
envelope and the run's size (`run_cost`, bounded by `check_cost`).  What
can run but not as one might expect (the same sensor faulted twice, more
faulty sensors than the isolation bank assumes, an enormous fault) gives
a `ScenarioWarning` that names the consequence.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import copy
import math
import re
import tomllib
import warnings
from importlib import resources
from pathlib import Path

import numpy as np

from ..simulation import SOLVE_IVP_METHODS
from ..sources import FAULT_KINDS

#: A checked scenario (`load_scenario`, `parse_scenario`).
Scenario = dict[str, Any]

__all__ = ['ScenarioError', 'ScenarioWarning', 'load_scenario',
           'parse_scenario', 'shipped_scenarios', 'scenario_table',
           'apply_setting', 'run_cost', 'check_cost',
           'integration_options', 'SENSORS',
           'ENVELOPE', 'LIMITS']

SENSORS = ('V', 'gamma', 'h', 'alpha', 'q')

#: The smallest fault of interest per sensor (m/s, rad, m, rad, rad/s):
#: the residual generators attenuate the disturbance in these units.
FAULT_SCALE = (10.0, 0.002, 50.0, 0.005, 0.005)

#: Candidate bounds on Theorem 3's ``||Gamma_2||`` (``diagnosis.
#: adaptation_bounds``): `design.augmented_observer`'s default, 10, and two
#: faster ones by sqrt(10).
ADAPTATION_BOUNDS = (10.0, 10 ** 1.5, 100.0)

#: Candidate d-dot intensities of Theorem 3's Kalman first stage
#: (``diagnosis.kalman_intensities``, departure D47), as multiples of the
#: disturbance's rate power ``(a w)^2 / 2``; ranked with the bounds above.
KALMAN_INTENSITIES = (1.0, 10.0, 100.0, 1000.0)


#: Default noise floor per sensor, as a fraction of the smallest fault of
#: interest (``diagnosis.fault_scale``): the paper's quietest sensor, h
#: (0.3 m of noise against a 50 m smallest fault).  The accuracy bound
#: (`design.estimation_bound`) assumes at least this noise on every
#: channel, since a channel without noise (gamma, alpha and q in
#: ``paper``) would make it zero.
NOISE_FLOOR = 0.006

#: The case study measures a fault's estimate from this long after its
#: onset (`run_case`'s fault RMSE): a fault must start this much before
#: the final time.
METRICS_DELAY = 5.0

#: Simultaneous sensor faults the case study's isolation bank assumes.
BANK_FAULTS = 2

#: Speed (m/s) and altitude (m) range of the winged-cone model's
#: aerodynamic fits (Mach 8-20 cruise about 30 km): the model's points
#: must lie inside it.
ENVELOPE = {'V': (2400.0, 6000.0), 'h': (24000.0, 45000.0)}

#: Default bounds of a run's size (`check_cost`); the command line's
#: ``--max-steps`` and ``--max-events`` raise the first two.
LIMITS = dict(steps=200_000, events=10_000, memory=4 * 2 ** 30)

#: Signals (states and outputs) per simulated loop, for the memory estimate.
_SIGNALS = 400

#: Fault parameters and the kinds that use them.
_KIND_PARAMS = {'omega': ('sinusoid',), 'phase': ('sinusoid',),
                'tau': ('drift',), 'period': ('intermittent',),
                'duty': ('intermittent',)}


class ScenarioError(ValueError):
    """A malformed scenario: the message names the offending key."""


class ScenarioWarning(UserWarning):
    """A scenario that runs, but not as its author may expect: the
    message names the keys and the consequence."""


def _number(value, key, minimum=None, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"scenario: '{key}' must be a number, got "
                            f"{type(value).__name__}")
    val = float(value)
    if not np.isfinite(val):
        raise ScenarioError(f"scenario: '{key}' must be finite")
    if positive and val <= 0:
        raise ScenarioError(f"scenario: '{key}' must be positive, got {val}")
    if minimum is not None and val < minimum:
        raise ScenarioError(f"scenario: '{key}' must be >= {minimum:g}, got "
                            f"{val}")
    return val


def _string(value, key, choices=None):
    if not isinstance(value, str):
        raise ScenarioError(f"scenario: '{key}' must be a string, got "
                            f"{type(value).__name__}")
    if choices is not None and value not in choices:
        raise ScenarioError(f"scenario: '{key}' must be one of "
                            f"{list(choices)}, got {value!r}")
    return value


def _flag(value, key):
    if not isinstance(value, bool):
        raise ScenarioError(f"scenario: '{key}' must be true or false, got "
                            f"{type(value).__name__}")
    return value


def _vector(value, key, size=None):
    if not isinstance(value, list):
        raise ScenarioError(f"scenario: '{key}' must be a list of numbers")
    vals = [_number(v, f"{key}[{k}]") for k, v in enumerate(value)]
    if size is not None and len(vals) != size:
        raise ScenarioError(f"scenario: '{key}' must have {size} entries, "
                            f"got {len(vals)}")
    return vals


def _positive_list(value, key, empty=False):
    vals = _vector(value, key)
    if not vals and not empty:
        raise ScenarioError(f"scenario: '{key}' must not be empty")
    for k, v in enumerate(vals):
        if not (np.isfinite(v) and v > 0):
            raise ScenarioError(f"scenario: '{key}[{k}]' must be a positive "
                                f"number, got {v!r}")
    if len(set(vals)) != len(vals):
        raise ScenarioError(f"scenario: '{key}' lists a value twice")
    return vals


def _table(value, key):
    if not isinstance(value, dict):
        raise ScenarioError(f"scenario: '{key}' must be a table")
    return value


def _known(table, key, allowed):
    for k in table:
        if k not in allowed:
            where = f"{key}.{k}" if key else k
            raise ScenarioError(f"scenario: unknown key '{where}'")


_TOP = ('name', 'description', 'plant', 'final_time', 'output_step', 'seed',
        'model', 'initial', 'desired', 'faults', 'disturbance', 'noise',
        'structure', 'uncertainty', 'diagnosis', 'command', 'integration')
_FAULT = ('sensor', 'kind', 'onset', 'magnitude', 'omega', 'phase', 'tau',
          'period', 'duty', 'end')
_UNCERTAIN = ('dm', 'dIyy', 'dS', 'dSs', 'dce', 'dcq', 'drho')


def parse_scenario(data: Mapping[str, Any],
                   source: str = 'scenario') -> Scenario:
    """Check a scenario table and return it normalised (a plain dict).

    Parameters
    ----------
    data : dict
        The scenario table (as read from TOML).
    source : str, optional
        Where it came from, for messages; its stem is the default
        ``name``.

    Raises
    ------
    ScenarioError
        Naming the key that is unknown, mistyped or out of range.

    Examples
    --------
    >>> sc = hfv.parse_scenario({'plant': 'fuzzy', 'final_time': 30.0,
    ...                         'noise': {'gain': [0.1, 0, 0.3, 0, 0]}})
    >>> sc['plant'], sc['final_time'], sc['faults']
    ('fuzzy', 30.0, [])

    A run without noise cannot size thresholds from bounds (an exact
    model bounds the decoupled residuals by zero):

    >>> hfv.parse_scenario({'final_time': 30.0})
    Traceback (most recent call last):
    ...
    ftc.hfv.scenario.ScenarioError: scenario: 'noise' is zero, and 'diagnosis.thresholds' = 'bounds' sizes each threshold from the noise, disturbance and model error that reach it; give the sensors noise or use diagnosis.thresholds = 'paper'
    >>> hfv.parse_scenario({'final_tme': 10.0})
    Traceback (most recent call last):
    ...
    ftc.hfv.scenario.ScenarioError: scenario: unknown key 'final_tme'
    """
    data = _table(copy.deepcopy(data), '')
    _known(data, '', _TOP)
    out = dict(
        name=_string(data.get('name', Path(str(source)).stem), 'name'),
        description=_string(data.get('description', ''), 'description'),
        plant=_string(data.get('plant', 'fuzzy'), 'plant',
                      ('fuzzy', 'nonlinear')),
        final_time=_number(data.get('final_time', 60.0), 'final_time',
                           positive=True),
        output_step=_number(data.get('output_step', 0.01), 'output_step',
                            positive=True),
    )
    seed = data.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError("scenario: 'seed' must be a nonnegative integer")
    out['seed'] = seed
    if out['output_step'] >= out['final_time']:
        raise ScenarioError("scenario: 'output_step' must be smaller than "
                            "'final_time'")

    model = _table(data.get('model', {}), 'model')
    _known(model, 'model', ('reference', 'points', 'premise', 'aero',
                            'thrust', 'curvature'))
    points = model.get('points', [[3750.0, 33500.0], [3850.0, 34500.0]])
    if not isinstance(points, list) or len(points) != 2:
        raise ScenarioError("scenario: 'model.points' must list two "
                            "[V, h] points")
    out['model'] = dict(
        reference=_vector(model.get('reference', [3750.0, 33500.0]),
                          'model.reference', 2),
        points=[_vector(p, f"model.points[{k}]", 2)
                for k, p in enumerate(points)],
        premise=_string(model.get('premise', 'paper'), 'model.premise',
                        ('paper', 'speed')),
        aero=_string(model.get('aero', 'mach15'), 'model.aero',
                     ('mach15', 'mach')),
        thrust=_string(model.get('thrust', 'standard'), 'model.thrust',
                       ('standard', 'alternate')),
        curvature=_number(model.get('curvature', 0.0), 'model.curvature',
                          0.0))

    for part in ('initial', 'desired'):
        table = _table(data.get(part, {}), part)
        _known(table, part, SENSORS)
        out[part] = [_number(table.get(s, 0.0), f"{part}.{s}")
                     for s in SENSORS]

    integ = _table(data.get('integration', {}), 'integration')
    _known(integ, 'integration', ('rtol', 'atol', 'method'))
    # RK45 tolerances: 1e-4 / 1e-6 gives the figures of merit of the paper
    # scenario to 5 digits of the 1e-6 / 1e-8 run, with a third of the
    # right-hand-side evaluations.
    out['integration'] = dict(
        rtol=_number(integ.get('rtol', 1e-4), 'integration.rtol',
                     positive=True),
        atol=_number(integ.get('atol', 1e-6), 'integration.atol',
                     positive=True),
        method=_string(integ.get('method', 'RK45'), 'integration.method',
                       SOLVE_IVP_METHODS))

    cmd = _table(data.get('command', {}), 'command')
    _known(cmd, 'command', ('tau',))
    out['command'] = dict(tau=_number(cmd.get('tau', 0.0), 'command.tau',
                                      0.0))

    faults = data.get('faults', [])
    if not isinstance(faults, list):
        raise ScenarioError("scenario: 'faults' must be an array of tables")
    out['faults'] = []
    for k, fault in enumerate(faults):
        key = f"faults[{k}]"
        fault = _table(fault, key)
        _known(fault, key, _FAULT)
        for need in ('sensor', 'kind', 'onset', 'magnitude'):
            if need not in fault:
                raise ScenarioError(f"scenario: '{key}.{need}' is missing")
        sensor = _string(fault['sensor'], f"{key}.sensor")
        if sensor not in SENSORS:
            raise ScenarioError(f"scenario: '{key}.sensor' {sensor!r} is not "
                                f"a sensor ({', '.join(SENSORS)})")
        item = dict(sensor=sensor,
                    kind=_string(fault['kind'], f"{key}.kind", FAULT_KINDS),
                    onset=_number(fault['onset'], f"{key}.onset", 0.0),
                    magnitude=_number(fault['magnitude'],
                                      f"{key}.magnitude"))
        for opt in ('omega', 'phase'):
            if opt in fault:
                item[opt] = _number(fault[opt], f"{key}.{opt}")
        for opt in ('tau', 'period'):
            if opt in fault:
                item[opt] = _number(fault[opt], f"{key}.{opt}", positive=True)
        for opt, kinds in _KIND_PARAMS.items():
            if opt in fault and item['kind'] not in kinds:
                raise ScenarioError(
                    f"scenario: '{key}.{opt}' does not apply to a "
                    f"{item['kind']} fault (only to: {', '.join(kinds)}); "
                    f"remove it")
        if 'duty' in fault:
            item['duty'] = _number(fault['duty'], f"{key}.duty",
                                   positive=True)
            if item['duty'] > 1:
                raise ScenarioError(f"scenario: '{key}.duty' must lie in "
                                    f"(0, 1], got {item['duty']}")
        if 'end' in fault:
            item['end'] = _number(fault['end'], f"{key}.end", item['onset'])
            if item['end'] <= item['onset']:
                raise ScenarioError(
                    f"scenario: '{key}.end' ({item['end']:g} s) must come "
                    f"after '{key}.onset' ({item['onset']:g} s)")
        out['faults'].append(item)

    dist = _table(data.get('disturbance', {}), 'disturbance')
    _known(dist, 'disturbance', ('D', 'amplitude', 'omega', 'phase'))
    out['disturbance'] = dict(
        D=_vector(dist.get('D', [0.0] * 5), 'disturbance.D', 5),
        amplitude=_number(dist.get('amplitude', 0.0),
                          'disturbance.amplitude'),
        omega=_number(dist.get('omega', 0.0), 'disturbance.omega'),
        phase=_number(dist.get('phase', 0.0), 'disturbance.phase'))

    noise = _table(data.get('noise', {}), 'noise')
    _known(noise, 'noise', ('gain', 'std', 'sample', 'floor'))
    out['noise'] = dict(
        gain=_vector(noise.get('gain', [0.0] * 5), 'noise.gain', 5),
        std=_number(noise.get('std', 1.0), 'noise.std', 0.0),
        sample=_number(noise.get('sample', out['output_step']),
                       'noise.sample', positive=True),
        # The noise the accuracy bound assumes at least, per sensor
        # (sensor units); by default NOISE_FLOOR times diagnosis.
        # fault_scale, filled in below.
        floor=None if 'floor' not in noise else
        _vector(noise['floor'], 'noise.floor', 5))
    if out['noise']['floor'] is not None and min(out['noise']['floor']) < 0:
        raise ScenarioError("scenario: 'noise.floor' must be nonnegative")

    struct = _table(data.get('structure', {}), 'structure')
    _known(struct, 'structure', ('kind', 'switch_time'))
    out['structure'] = dict(
        kind=_string(struct.get('kind', 'literal'), 'structure.kind',
                     ('literal', 'derived', 'none')),
        switch_time=_number(struct.get('switch_time', 20.0),
                            'structure.switch_time', 0.0))

    unc = _table(data.get('uncertainty', {}), 'uncertainty')
    _known(unc, 'uncertainty', _UNCERTAIN)
    out['uncertainty'] = {k: _number(unc.get(k, 0.0), f"uncertainty.{k}",
                                     -0.99) for k in _UNCERTAIN}

    diag = _table(data.get('diagnosis', {}), 'diagnosis')
    _known(diag, 'diagnosis', ('evaluation', 'tau', 'epsilon', 'beta',
                               'hold', 'decay', 'max_rate',
                               'estimator_decay', 'estimator_decay_floor',
                               'estimator_max_rate', 'adaptation_bounds',
                               'kalman_intensities', 'standby',
                               'thresholds',
                               'margin', 'false_alarm', 'fault_scale',
                               'fault_band', 'fault_ramp', 'settle',
                               'latency', 'fault_limit', 'state_limit',
                               'disturbance_limit',
                               'attenuation', 'pi_objective',
                               'pi_attenuation', 'uncertainty_box',
                               'isolation_box', 'isolation_faults',
                               'adaptive_thresholds', 'mean_test',
                               'consistency',
                               'consistency_fallback', 'handover'))
    out['diagnosis'] = dict(
        evaluation=_string(diag.get('evaluation', 'rms'),
                           'diagnosis.evaluation', ('raw', 'lowpass', 'rms')),
        tau=_number(diag.get('tau', 0.5), 'diagnosis.tau', positive=True),
        epsilon=_number(diag.get('epsilon', 0.5), 'diagnosis.epsilon',
                        positive=True),
        beta=_number(diag.get('beta', 1.0), 'diagnosis.beta', 1.0),
        hold=_number(diag.get('hold', 1.0), 'diagnosis.hold',
                     positive=True),
        decay=_number(diag.get('decay', 0.05), 'diagnosis.decay',
                      positive=True),
        max_rate=_number(diag.get('max_rate', 10.0), 'diagnosis.max_rate',
                         positive=True),
        estimator_decay=_number(diag.get('estimator_decay', 0.01),
                                'diagnosis.estimator_decay', positive=True),
        # The slowest decay accepted for a set whose estimator cannot
        # meet estimator_decay (None: no slower design).
        estimator_decay_floor=None if diag.get('estimator_decay_floor') is None
        else _number(diag['estimator_decay_floor'],
                     'diagnosis.estimator_decay_floor', positive=True),
        # No mode of an estimator block, as it runs, outside the disk
        # |s| <= estimator_max_rate (departure D42; None: no bound).
        estimator_max_rate=None if diag.get('estimator_max_rate') is None
        else _number(diag['estimator_max_rate'],
                     'diagnosis.estimator_max_rate', positive=True),
        # Candidate bounds on Theorem 3's ||Gamma_2||: each is designed and
        # the one with the smallest predicted estimation error is kept
        # (departure D44); one entry fixes it.
        adaptation_bounds=_positive_list(
            diag.get('adaptation_bounds', list(ADAPTATION_BOUNDS)),
            'diagnosis.adaptation_bounds'),
        # Theorem 3 with a Kalman filter's gains as its first stage, at
        # these multiples of the disturbance's rate power, ranked with the
        # bounds (departure D47; empty: the LMI first stage only).
        kalman_intensities=_positive_list(
            diag.get('kalman_intensities', list(KALMAN_INTENSITIES)),
            'diagnosis.kalman_intensities', empty=True),
        standby=_flag(diag.get('standby', False), 'diagnosis.standby'),
        thresholds=_string(diag.get('thresholds', 'bounds'),
                           'diagnosis.thresholds', ('bounds', 'paper')),
        margin=_number(diag.get('margin', 1.25), 'diagnosis.margin', 1.0),
        false_alarm=_number(diag.get('false_alarm', 1e-6),
                            'diagnosis.false_alarm', positive=True),
        fault_scale=_vector(diag.get('fault_scale', list(FAULT_SCALE)),
                            'diagnosis.fault_scale', 5),
        # The faults of interest besides biases: sinusoids in this band
        # (rad/s) and ramps of this rise time (s); they set how surely
        # each observer fires (its fault signature).
        fault_band=_vector(diag.get('fault_band', [0.5, 2.0]),
                           'diagnosis.fault_band', 2),
        fault_ramp=_number(diag.get('fault_ramp', 10.0),
                           'diagnosis.fault_ramp', positive=True),
        settle=_number(diag.get('settle', 2.0), 'diagnosis.settle', 0.0),
        # A candidate set is admitted only once the observers that surely
        # fire on its sensors have had their response time since the
        # latest firing (false: every candidate at once, after `settle`).
        latency=_flag(diag.get('latency', True), 'diagnosis.latency'),
        attenuation=_flag(diag.get('attenuation', True),
                          'diagnosis.attenuation'),
        # The PI baseline's design: 'disturbance' (default) minimises its
        # L2 gain from d-dot to the disturbance error with every mode in
        # the disk |s| <= max_rate; 'gains' is the earlier baseline, the
        # smallest gains that meet estimator_decay, which on `paper`
        # barely follows the 1.05 rad/s disturbance (departure D37).
        pi_objective=_string(diag.get('pi_objective', 'disturbance'),
                             'diagnosis.pi_objective',
                             ('disturbance', 'gains')),
        # With 'gains': the weight of a bound on that L2 gain in the
        # objective (0: none; on `paper` weights of 1 and 100 did not
        # help).
        pi_attenuation=_number(diag.get('pi_attenuation', 0.0),
                               'diagnosis.pi_attenuation', 0.0),
        # On the nonlinear plant, the thresholds from bounds count the T-S
        # model's error along the nominal run at every corner of a
        # relative box on the seven uncertain parameters (0: the nominal
        # vehicle only): the detector's box and the bank's.
        uncertainty_box=_number(diag.get('uncertainty_box', 0.0),
                                'diagnosis.uncertainty_box', 0.0),
        isolation_box=_number(diag.get('isolation_box', 0.0),
                              'diagnosis.isolation_box', 0.0),
        # The largest fault per sensor that a bank observer ignoring the
        # sensor must stay quiet under: its thresholds then also count
        # the model error along the nominal runs with such faults on its
        # ignored sensors (envelope.fault_runs; None: the fault-free run
        # only).  It matters where the model error does: on the nonlinear
        # plant, or with a box.
        isolation_faults=None if diag.get('isolation_faults') is None
        else _vector(diag['isolation_faults'], 'diagnosis.isolation_faults',
                     5))
    # On the nonlinear plant: the bank's thresholds add, online, the bound
    # of the residual that the model error causes at the measurements,
    # with the ignored sensors anywhere within isolation_faults (the
    # fault runs of isolation_faults are then not counted; D40).
    out['diagnosis']['adaptive_thresholds'] = _flag(
        diag.get('adaptive_thresholds', False),
        'diagnosis.adaptive_thresholds')
    # Each bank channel is also tested on its signed low-pass over tau,
    # against its own bound (departure D46): a slow ramp that the RMS of
    # the noise hides still moves the mean.
    out['diagnosis']['mean_test'] = _flag(diag.get('mean_test', False),
                                          'diagnosis.mean_test')
    # Withdraw a decided set's compensation once its compensated residual
    # has left its fault-free bound for `hold` seconds (D41).
    out['diagnosis']['consistency'] = _flag(
        diag.get('consistency', False), 'diagnosis.consistency')
    # What a withdrawn set's fault estimates fade to: zero, or their
    # values when its compensated residual first left its bound.
    out['diagnosis']['consistency_fallback'] = _string(
        diag.get('consistency_fallback', 'zero'),
        'diagnosis.consistency_fallback', ('zero', 'hold'))
    # The time constant (s) of the compensation's bumpless handover
    # between decided sets (None: at once, the paper).
    out['diagnosis']['handover'] = None if 'handover' not in diag else \
        _number(diag['handover'], 'diagnosis.handover', positive=True)
    if out['diagnosis']['handover'] is not None and \
            out['diagnosis']['consistency_fallback'] == 'hold':
        raise ScenarioError("scenario: 'diagnosis.handover' fades a withdrawn "
                            "set's compensation to zero; it does not combine "
                            "with 'diagnosis.consistency_fallback' = \"hold\"")
    if out['diagnosis']['isolation_faults'] is not None and \
            min(out['diagnosis']['isolation_faults']) < 0:
        raise ScenarioError("scenario: 'diagnosis.isolation_faults' must be "
                            "nonnegative")
    for key in ('uncertainty_box', 'isolation_box'):
        if not out['diagnosis'][key] < 1.0:
            raise ScenarioError(f"scenario: 'diagnosis.{key}' must be "
                                f"below 1")
    if not out['diagnosis']['false_alarm'] < 0.5:
        raise ScenarioError("scenario: 'diagnosis.false_alarm' must be "
                            "below 0.5")
    band = out['diagnosis']['fault_band']
    if not 0 <= band[0] <= band[1]:
        raise ScenarioError("scenario: 'diagnosis.fault_band' must be "
                            "[low, high] with 0 <= low <= high")
    if min(out['diagnosis']['fault_scale']) <= 0:
        raise ScenarioError("scenario: 'diagnosis.fault_scale' must be "
                            "positive")
    if out['diagnosis']['max_rate'] <= out['diagnosis']['decay']:
        raise ScenarioError("scenario: 'diagnosis.max_rate' must exceed "
                            "'diagnosis.decay'")
    if out['diagnosis']['estimator_max_rate'] is not None and \
            out['diagnosis']['estimator_max_rate'] <= out['diagnosis'][
                'estimator_decay']:
        raise ScenarioError("scenario: 'diagnosis.estimator_max_rate' must "
                            "exceed 'diagnosis.estimator_decay'")
    floor = out['diagnosis']['estimator_decay_floor']
    if floor is not None and floor > out['diagnosis']['estimator_decay']:
        raise ScenarioError(
            f"scenario: 'diagnosis.estimator_decay_floor' ({floor:g}) must "
            f"not exceed 'diagnosis.estimator_decay' "
            f"({out['diagnosis']['estimator_decay']:g}): it is the slowest "
            f"decay accepted for a set that cannot meet the latter")
    if out['diagnosis']['adaptive_thresholds']:
        for key, ok, need in (
                ('thresholds', out['diagnosis']['thresholds'] == 'bounds',
                 "'diagnosis.thresholds' = \"bounds\""),
                ('plant', out['plant'] == 'nonlinear' or
                 out['diagnosis']['isolation_box'] > 0,
                 "'plant' = \"nonlinear\" or 'diagnosis.isolation_box' > 0 "
                 "(on the nominal T-S plant the model is the plant)"),
                ('isolation_faults',
                 out['diagnosis']['isolation_faults'] is not None,
                 "'diagnosis.isolation_faults' (the fault range of the "
                 "sensors each observer ignores)")):
            if not ok:
                raise ScenarioError(f"scenario: 'diagnosis."
                                    f"adaptive_thresholds' needs {need}")
    if out['diagnosis']['mean_test']:
        for ok, need in (
                (out['diagnosis']['thresholds'] == 'bounds',
                 "'diagnosis.thresholds' = \"bounds\" (its thresholds are "
                 "bounds)"),
                (not out['diagnosis']['adaptive_thresholds'],
                 "'diagnosis.adaptive_thresholds' = false"),
                (out['diagnosis']['evaluation'] != 'raw',
                 "a filtered 'diagnosis.evaluation' (\"rms\" or "
                 "\"lowpass\")")):
            if not ok:
                raise ScenarioError(f"scenario: 'diagnosis.mean_test' needs "
                                    f"{need}")
    if out['diagnosis']['pi_objective'] == 'disturbance':
        if out['diagnosis']['pi_attenuation']:
            raise ScenarioError(
                "scenario: 'diagnosis.pi_attenuation' weighs the PI "
                "baseline's bound against its gains and needs "
                "'diagnosis.pi_objective' = \"gains\" (\"disturbance\" "
                "minimises the bound itself)")
        if out['diagnosis']['max_rate'] <= out['diagnosis'][
                'estimator_decay']:
            raise ScenarioError(
                "scenario: 'diagnosis.max_rate' (the radius of the PI "
                "baseline's modes) must exceed 'diagnosis.estimator_decay'")
    # The estimators' plausibility limits (None: the case study's default
    # for the state, none for the faults).
    for key, size in (('state_limit', 5), ('fault_limit', 5)):
        val = None
        if key in diag:
            val = _vector(diag[key], f'diagnosis.{key}', size)
            if not min(val) > 0:
                raise ScenarioError(f"scenario: 'diagnosis.{key}' must be "
                                    f"positive")
        out['diagnosis'][key] = val
    # In the disturbance's own units (None: unchecked, the default;
    # departure D36 gives the measurements).
    out['diagnosis']['disturbance_limit'] = None if \
        'disturbance_limit' not in diag else _number(
            diag['disturbance_limit'], 'diagnosis.disturbance_limit',
            positive=True)
    if out['noise']['floor'] is None:
        out['noise']['floor'] = [NOISE_FLOOR * v for v in
                                 out['diagnosis']['fault_scale']]
    _semantics(out)
    return out


def integration_options(sc: Scenario) -> dict[str, Any]:
    """The scenario's integrator settings as `ftc.simulate` takes them.

    Parameters
    ----------
    sc : dict
        A parsed scenario (`parse_scenario`, `load_scenario`).

    Returns
    -------
    dict
        ``rtol``, ``atol`` and ``solve_ivp_method``.

    Examples
    --------
    >>> integration_options(load_scenario('nonlinear'))
    {'rtol': 0.0001, 'atol': 1e-06, 'solve_ivp_method': 'BDF'}
    """
    integ = sc['integration']
    return dict(rtol=integ['rtol'], atol=integ['atol'],
                solve_ivp_method=integ['method'])


def _semantics(sc):
    """What the schema alone cannot see: times against the run, points
    against the envelope, the faults against the isolation bank."""
    tf = sc['final_time']
    for k, f in enumerate(sc['faults']):
        key = f"faults[{k}].onset"
        if f['onset'] >= tf:
            raise ScenarioError(
                f"scenario: '{key}' ({f['onset']:g} s) is not before "
                f"'final_time' ({tf:g} s): the fault would never act")
        if f['onset'] + METRICS_DELAY > tf:
            raise ScenarioError(
                f"scenario: '{key}' ({f['onset']:g} s) is too close to "
                f"'final_time' ({tf:g} s): the fault estimate is measured "
                f"from {METRICS_DELAY:g} s after the onset; start it by "
                f"{tf - METRICS_DELAY:g} s or lengthen the run")
    noise = sc['noise']
    if sc['diagnosis']['thresholds'] == 'bounds' and not (
            noise['std'] > 0 and any(noise['gain'])):
        # An exact model without noise bounds the fault-free residuals of
        # the observers that decouple d by zero: thresholds would fire on
        # the integrator's rounding.
        raise ScenarioError(
            "scenario: 'noise' is zero, and 'diagnosis.thresholds' = "
            "'bounds' sizes each threshold from the noise, disturbance and "
            "model error that reach it; give the sensors noise or use "
            "diagnosis.thresholds = 'paper'")
    st = sc['structure']
    if st['kind'] != 'none' and st['switch_time'] >= tf:
        warnings.warn(ScenarioWarning(
            f"scenario: 'structure.switch_time' ({st['switch_time']:g} s) is "
            f"not before 'final_time' ({tf:g} s): the variable structure "
            f"never switches during this run (set structure.kind = 'none' "
            f"to say so)"), stacklevel=3)
    m = sc['model']

    def inside(name, val, what):
        lo, hi = ENVELOPE[name]
        if not lo <= val <= hi:
            unit = 'm/s' if name == 'V' else 'm'
            raise ScenarioError(
                f"scenario: {what.format(val=f'{val:g} {unit}')} outside "
                f"the winged-cone model's envelope ({lo:g}-{hi:g} {unit})")
    for key, (V, h) in [('model.reference', m['reference'])] + [
            (f"model.points[{k}]", p) for k, p in enumerate(m['points'])]:
        for name, val in (('V', V), ('h', h)):
            inside(name, val, f"'{key}' {name} = {{val}} is")
    V0, h0 = m['reference']
    for part in ('initial', 'desired'):
        for name, ref, col in (('V', V0, 0), ('h', h0, 2)):
            inside(name, ref + sc[part][col],
                   f"'{part}.{name}' takes {name} to {{val}} "
                   f"('model.reference' + deviation),")
        for name, col in (('gamma', 1), ('alpha', 3)):
            if abs(sc[part][col]) >= math.pi / 2:
                raise ScenarioError(
                    f"scenario: '{part}.{name}' ({sc[part][col]:g} rad) must "
                    f"lie within +-pi/2")
    seen = {}
    for k, f in enumerate(sc['faults']):
        seen.setdefault(f['sensor'], []).append(k)
    for sensor, idx in seen.items():
        if len(idx) > 1:
            keys = ' and '.join(f"faults[{k}]" for k in idx)
            warnings.warn(ScenarioWarning(
                f"scenario: {keys} all act on sensor {sensor!r}: their "
                f"values add up, and the diagnosis sees one fault on "
                f"{sensor!r} (its estimate is compared with the sum)"),
                stacklevel=3)
    if len(seen) > BANK_FAULTS:
        warnings.warn(ScenarioWarning(
            f"scenario: 'faults' puts faults on {len(seen)} sensors "
            f"({', '.join(seen)}), the isolation bank assumes at most "
            f"{BANK_FAULTS}: no observer ignores all of them, so the "
            f"isolation cannot name the faulty set (expect no decision or "
            f"a wrong one)"), stacklevel=3)
    for k, f in enumerate(sc['faults']):
        scale = FAULT_SCALE[SENSORS.index(f['sensor'])]
        if abs(f['magnitude']) > 1e4 * scale:
            warnings.warn(ScenarioWarning(
                f"scenario: 'faults[{k}].magnitude' ({f['magnitude']:g}) is "
                f"{abs(f['magnitude']) / scale:.3g} times the smallest "
                f"fault of interest on {f['sensor']!r} ({scale:g}): the "
                f"loop will probably diverge and the run be stopped"),
                stacklevel=3)


def run_cost(sc: Scenario) -> dict[str, Any]:
    """Estimated size of a checked scenario's run, before it starts.

    Parameters
    ----------
    sc : dict
        A checked scenario (`parse_scenario`).

    Returns
    -------
    dict
        ``steps``: output samples and noise samples the integrator must
        meet (``final_time`` over the finer of ``output_step`` and
        ``noise.sample``); ``events``: abrupt changes that split the
        simulation (fault onsets and ends, an intermittent fault's
        switchings, the structure switch); ``memory``: bytes of the two
        simulated loops' stored trajectories (an estimate).

    Examples
    --------
    >>> cost = hfv.run_cost(hfv.load_scenario('paper'))
    >>> cost['steps'], cost['events']
    (6000, 3)
    """
    tf = sc['final_time']
    step = min(sc['output_step'], sc['noise']['sample'])
    steps = int(math.ceil(tf / step - 1e-9))
    events = 1 if sc['structure']['kind'] != 'none' and \
        sc['structure']['switch_time'] < tf else 0
    for f in sc['faults']:
        stop = min(f.get('end', math.inf), tf)
        events += 1 + (f.get('end', math.inf) <= tf)
        if f['kind'] == 'intermittent':
            events += 2 * int(math.ceil((stop - f['onset']) /
                                        f.get('period', 1.0)))
    samples = tf / sc['output_step'] + 1
    memory = int(2 * samples * _SIGNALS * 8)
    return dict(steps=steps, events=events, memory=memory)


def check_cost(sc: Scenario, max_steps: int | None = None,
               max_events: int | None = None,
               max_memory: int | None = None) -> dict[str, Any]:
    """Refuse a run whose estimated size (`run_cost`) exceeds a limit.

    Parameters
    ----------
    sc : dict
        A checked scenario.
    max_steps, max_events, max_memory : int, optional
        Limits; by default those of `LIMITS`.

    Returns
    -------
    dict
        The estimate.

    Raises
    ------
    ScenarioError
        Naming the estimate, the keys that drive it and the limit.

    Examples
    --------
    >>> sc = hfv.parse_scenario({'final_time': 1e4,
    ...                         'diagnosis': {'thresholds': 'paper'}})
    >>> hfv.check_cost(sc)
    Traceback (most recent call last):
    ...
    ftc.hfv.scenario.ScenarioError: scenario: the run needs about 1000000 integration steps ('final_time' 10000 s / 'output_step' or 'noise.sample' 0.01 s), above the limit 200000 (raise it with --max-steps)
    """
    cost = run_cost(sc)
    lim = dict(LIMITS)
    for key, val in (('steps', max_steps), ('events', max_events),
                     ('memory', max_memory)):
        if val is not None:
            lim[key] = val
    step = min(sc['output_step'], sc['noise']['sample'])
    if cost['steps'] > lim['steps']:
        raise ScenarioError(
            f"scenario: the run needs about {cost['steps']} integration "
            f"steps ('final_time' {sc['final_time']:g} s / 'output_step' or "
            f"'noise.sample' {step:g} s), above the limit {lim['steps']} "
            f"(raise it with --max-steps)")
    if cost['events'] > lim['events']:
        raise ScenarioError(
            f"scenario: the run has about {cost['events']} events (fault "
            f"onsets and ends, intermittent faults' 'period'), above the "
            f"limit {lim['events']} (raise it with --max-events)")
    if cost['memory'] > lim['memory']:
        raise ScenarioError(
            f"scenario: the run would store about "
            f"{cost['memory'] / 2 ** 30:.3g} GiB of trajectories "
            f"('final_time' / 'output_step'), above the limit "
            f"{lim['memory'] / 2 ** 30:.3g} GiB")
    return cost


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package.

    Examples
    --------
    >>> 'paper' in hfv.shipped_scenarios()
    True
    """
    folder = resources.files('ftc.hfv') / 'scenarios'
    return sorted(p.name[:-5] for p in folder.iterdir()
                  if p.name.endswith('.toml'))


def scenario_table(
        name_or_path: str | Path) -> tuple[dict[str, Any], str | Path]:
    """The raw TOML table of a scenario (a shipped name or a path), unchecked.

    `parse_scenario` normalises (``initial`` becomes a list, defaults are
    filled in) and does not accept its own output; edit this table instead
    (`apply_setting`) and check it with `parse_scenario`.

    Returns
    -------
    table : dict
    source : str or pathlib.Path
        The shipped name or the path, for `parse_scenario`.

    Parameters
    ----------
    name_or_path : str or path-like
        A shipped name (`shipped_scenarios`) or the path of a TOML file.

    Examples
    --------
    >>> table, source = hfv.scenario_table('paper')
    >>> table['faults'][0]['sensor'], source
    ('V', 'paper')
    """
    return read_toml(name_or_path, 'scenarios', shipped_scenarios(),
                     ScenarioError, 'scenario')


def read_toml(name_or_path, folder, shipped, error, what):
    """The table of a shipped TOML file of `folder` or of a path.

    Parameters
    ----------
    name_or_path : str or path-like
        A name in `shipped` or the path of a TOML file.
    folder : str
        The package folder of the shipped files (``'scenarios'``).
    shipped : sequence of str
        The shipped names.
    error : type
        The exception to raise (a `ValueError` subclass).
    what : str
        What the file is, for the one-line message.

    Returns
    -------
    table : dict
    source : str or pathlib.Path
    """
    text = str(name_or_path)
    path = Path(text)
    if not path.suffix and text in shipped:
        raw = (resources.files('ftc.hfv') / folder /
               f"{text}.toml").read_text()
        source = text
    elif path.is_file():
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise error(f"{what}: {path} cannot be read "
                        f"({exc.strerror or exc})") from None
        try:
            raw = raw.decode('utf-8')
        except UnicodeDecodeError:
            raise error(f"{what}: {path} is not a text file (not UTF-8); "
                        f"give a TOML file") from None
        source = path
    else:
        raise error(f"{what}: {text!r} is neither a shipped {what} "
                    f"({', '.join(shipped)}) nor a file")
    try:
        table = tomllib.loads(raw)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what}: {source} is not valid TOML ({exc})") from None
    if not table:
        raise error(f"{what}: {source} is empty: it sets no key (the "
                    f"defaults alone are not a {what}; see the shipped "
                    f"ones)")
    return table, source


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and check a scenario: a shipped name or a path to a TOML file.

    Parameters
    ----------
    name_or_path : str or path
        A shipped scenario's name (`shipped_scenarios`) or a TOML file.

    Examples
    --------
    >>> sc = hfv.load_scenario('paper')
    >>> [f['sensor'] for f in sc['faults']], sc['structure']['switch_time']
    (['V', 'h'], 20.0)
    """
    data, source = scenario_table(name_or_path)
    return parse_scenario(data, source)


_STEP = re.compile(r'^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$')


def apply_setting(table: dict[str, Any], setting: str) -> dict[str, Any]:
    """Set one dotted key of a raw scenario table from ``KEY=VALUE`` text.

    The key is dotted (``diagnosis.epsilon``), with ``[k]`` to index an
    array of tables (``faults[0].magnitude``); missing tables are created.
    The value is read as a TOML value (``30.0``, ``"bias"``, ``[1, 2]``,
    ``[{sensor = "V", kind = "bias", onset = 20.0, magnitude = 30.0}]``);
    text that is not TOML is taken as a string (``plant=nonlinear``).
    Check the result with `parse_scenario`.

    Parameters
    ----------
    table : dict
        A raw scenario table (`scenario_table`), changed in place.
    setting : str
        ``KEY=VALUE``.

    Returns
    -------
    dict
        `table`.

    Examples
    --------
    >>> table, _ = hfv.scenario_table('paper')
    >>> _ = hfv.apply_setting(table, 'faults[0].magnitude=12.5')
    >>> _ = hfv.apply_setting(table, 'plant=nonlinear')
    >>> sc = hfv.parse_scenario(table)
    >>> sc['faults'][0]['magnitude'], sc['plant']
    (12.5, 'nonlinear')
    >>> hfv.apply_setting(table, 'faults[5].onset=3')
    Traceback (most recent call last):
    ...
    ftc.hfv.scenario.ScenarioError: --set faults[5].onset: 'faults' has 2 entries
    """
    key, sep, text = str(setting).partition('=')
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {setting}: expected KEY=VALUE")
    try:
        value = tomllib.loads(f"v = {text.strip()}")['v']
    except tomllib.TOMLDecodeError:
        value = text.strip()
    steps = []
    for part in key.split('.'):
        match = _STEP.match(part)
        if match is None:
            raise ScenarioError(f"--set {key}: {part!r} is not a key")
        steps.append((match[1], None if match[2] is None else
                      int(match[2])))
    node = table
    for n, (name, index) in enumerate(steps):
        last = n == len(steps) - 1
        if not isinstance(node, dict):
            raise ScenarioError(f"--set {key}: {name!r} is not inside a "
                                f"table")
        if index is None:
            if last:
                node[name] = value
            else:
                node = node.setdefault(name, {})
            continue
        items = node.get(name)
        if not isinstance(items, list):
            raise ScenarioError(f"--set {key}: {name!r} is not an array")
        if index >= len(items):
            raise ScenarioError(f"--set {key}: {name!r} has {len(items)} "
                                f"entries")
        if last:
            items[index] = value
        else:
            node = items[index]
    return table
