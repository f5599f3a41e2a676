"""A small example loop that can be checked by hand: 4 sensors, 2 faulty.

`four_sensor_example` builds a two-rule linear T-S plant with four states,
all measured, two inputs and a disturbance on x4; a bias of 1 on sensor
x1 from t = 10 s and a sinusoid ``0.5 sin(t)`` on sensor x3 from t = 15 s;
and all blocks: detection, the bank of 6 isolation observers, the
parallel augmented observers and PI observers, and the nominal or FTC
controller.  Any two healthy sensors observe the state (the coupling is
cyclic), so every pair is isolable.  The disturbance enters x4, so a fault
on the x4 sensor hides it from the estimator's law: the sets that include
x4 get Theorem 3's coupled form.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

import design
import fuzzyt2

from .assembly import create_ftc_loop, initial_state
from .controllers import create_fuzzy_controller_iosystem
from .detection import create_detection_iosystem
from .estimation import (create_augmented_observer_iosystem,
                         create_pi_observer_iosystem)
from .isolation import create_isolation_iosystem
from .plant import create_plant_iosystem
from .sources import (SensorFault, create_disturbance_iosystem,
                      create_reference_iosystem, create_sensor_iosystem)

__all__ = ['four_sensor_model', 'four_sensor_example']

STATES = ['x1', 'x2', 'x3', 'x4']


def four_sensor_model() -> fuzzyt2.IT2TSSystem:
    """The two-rule plant of the example (premise x1).

    Examples
    --------
    >>> model = ftc.examples.four_sensor_model()
    >>> model.nstates, model.noutputs, model.nrules
    (4, 4, 2)
    """
    A1 = np.array([[-1.0, 1.0, 0.0, 0.0], [0.0, -1.0, 1.0, 0.0],
                   [0.0, 0.0, -1.0, 1.0], [1.0, 0.0, 0.0, -1.5]])
    A2 = A1.copy()
    A2[0, 0], A2[2, 2] = -0.7, -1.4
    B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])
    near = fuzzyt2.GaussianUncertainStd(0.0, 0.8, 1.2, name='near')
    far = fuzzyt2.Complement(near, name='far')
    rules = [fuzzyt2.Rule({'x1': near}, A1, B, np.eye(4), name='R1'),
             fuzzyt2.Rule({'x1': far}, A2, B, np.eye(4), name='R2')]
    return fuzzyt2.it2ts(rules, states=STATES, inputs=['u1', 'u2'],
                         outputs=[f"y_{s}" for s in STATES], name='model')


def four_sensor_example(ftc: bool = True, noise_std: float = 0.01,
                        epsilon: float | None = None, evaluation: str = 'rms',
                        tau: float = 0.5, noise_sample: float = 0.1,
                        mean_test: bool = False,
                        solver: str = 'clarabel') -> SimpleNamespace:
    """Designs, blocks and the assembled loop of the example.

    Parameters
    ----------
    ftc : bool, optional
        FTC controller (True) or the nominal one.
    noise_std : float, optional
        Standard deviation of the sensor noise (all channels).
    epsilon : float, optional
        The paper's threshold of the detection and reduced residual norms;
        by default every residual channel gets its own threshold from its
        fault-free bound (`design.residual_bound`).
    evaluation, tau : optional
        Residual evaluation.
    noise_sample : float, optional
        Sample time of the noise signal the loop will be simulated with
        (for the thresholds' noise bound).
    mean_test : bool, optional
        The bank also tests each channel's signed low-pass against its
        own bound (`ftc.create_isolation_iosystem`'s ``mean_thresholds``);
        needs the thresholds from bounds (no `epsilon`).
    solver : str, optional

    Returns
    -------
    types.SimpleNamespace
        ``model``, ``designs`` (the `design.MethodDesign`), the blocks, ``loop``, ``X0``,
        ``faults``, ``D``, ``disturbance`` (the function d(t)), ``yd``.

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> len(ex.isolation.faulty_sets), ex.loop.nstates > 50
    (6, True)
    """
    model = four_sensor_model()
    D = np.array([0.0, 0.0, 0.0, 1.0])
    yd = np.array([0.5, 0.0, 0.0, 0.0])

    def d(t):
        return 0.2 * np.sin(0.5 * t)

    md = design.method_designs(
        model, D, faults=2, nominal_options=dict(active=0.0),
        detection_options=dict(decay=0.3, active=0.0, disturbance=D),
        bank_options=dict(decay=0.3, active=0.0, disturbance=D),
        estimator_options=dict(decay=0.2), pi_options=dict(decay=0.2),
        ftc_options=dict(active=0.0), labels=STATES, solver=solver)
    nom, det_design, bank = md.nominal, md.detection, md.bank
    faults = {'x1': SensorFault('bias', 10.0, 1.0),
              'x3': SensorFault('sinusoid', 15.0, 0.5, omega=1.0)}
    plant = create_plant_iosystem(model, D=D, sensors=STATES)
    sensors = create_sensor_iosystem(STATES, faults,
                                     noise_gain=noise_std * np.eye(4))
    dist = create_disturbance_iosystem(d)
    ref = create_reference_iosystem(yd, [f"yd_{s}" for s in STATES])
    if mean_test and epsilon is not None:
        raise ValueError("'mean_test' needs the thresholds from bounds: "
                         "leave 'epsilon' None")
    bounds = dict(d_bound=0.2, noise_std=[noise_std] * 4,
                  noise_sample=noise_sample, tau=tau, active=[0.0])
    mean_J = md.residual_bounds(model, D, evaluation='mean', **bounds)[1] \
        if mean_test else None
    if epsilon is None:
        det_J, iso_J = md.residual_bounds(model, D, evaluation=evaluation,
                                          **bounds)
    else:
        det_J, iso_J = design.threshold(det_design, epsilon=epsilon), epsilon
    det = create_detection_iosystem(model, det_design, det_J,
                                    evaluation=evaluation, tau=tau)
    iso = create_isolation_iosystem(model, bank, iso_J,
                                    evaluation=evaluation, tau=tau,
                                    enable='det_latch',
                                    mean_thresholds=mean_J)
    est = create_augmented_observer_iosystem(model, md.estimators,
                                             select='iso_set')
    pio = create_pi_observer_iosystem(model, md.pi_observers,
                                      select='iso_set')
    ctrl = create_fuzzy_controller_iosystem(model, nom, ftc=ftc, D=D)
    loop = create_ftc_loop(plant, sensors, ctrl, disturbance=dist,
                           reference=ref, detector=det, isolation=iso,
                           estimator=est, pi_observer=pio)
    return SimpleNamespace(
        model=model, loop=loop, X0=initial_state(loop, np.zeros(4), yd),
        designs=md,
        plant=plant, sensors=sensors, disturbance_block=dist, reference=ref,
        detector=det, isolation=iso, estimator=est, pi_observer=pio,
        controller=ctrl, faults=faults, D=D, disturbance=d, yd=yd,
        states=STATES)
