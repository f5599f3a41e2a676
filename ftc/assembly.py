"""Assemble the closed loop from blocks with `control.interconnect`.

The blocks find each other by signal names: the plant's ``y_<sensor>``
feed the sensor block, whose ``ym_<sensor>`` feed the observers and the
controller; the controller's outputs are the plant's inputs; the
estimator's ``est_xfw_<sensor>`` and ``est_dhat`` feed the FTC controller;
``iso_index`` selects the estimator's design.  The only external inputs
are the noise channels.  Every block input must have a source: an input
left unconnected is an error at assembly, with its name.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .protocol import block_info

__all__ = ['create_ftc_loop', 'initial_state']

_ROLES = ('plant', 'sensors', 'disturbance', 'reference', 'detector',
          'isolation', 'estimator', 'pi_observer', 'controller')


def create_ftc_loop(plant: ct.NonlinearIOSystem, sensors: ct.NonlinearIOSystem,
                    controller: ct.NonlinearIOSystem,
                    disturbance: ct.NonlinearIOSystem | None = None,
                    reference: ct.NonlinearIOSystem | None = None,
                    detector: ct.NonlinearIOSystem | None = None,
                    isolation: ct.NonlinearIOSystem | None = None,
                    estimator: ct.NonlinearIOSystem | None = None,
                    pi_observer: ct.NonlinearIOSystem | None = None,
                    extra: Sequence[ct.NonlinearIOSystem] = (),
                    name: str = 'loop') -> ct.InterconnectedSystem:
    """The closed loop: plant, sources, diagnosis, estimation, control.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        From `create_plant_iosystem`.
    sensors : control.NonlinearIOSystem
        From `create_sensor_iosystem` (its noise inputs become the loop's
        external inputs).
    controller : control.NonlinearIOSystem
        Nominal or FTC controller.
    disturbance, reference, detector, isolation, estimator, pi_observer
        Optional blocks.
    extra : sequence, optional
        Further blocks.
    name : str, optional

    Returns
    -------
    control.InterconnectedSystem
        Outputs: every output of every block.  Attributes ``blocks`` (role
        -> block) and ``external`` (names of the external inputs).

    Raises
    ------
    ValueError
        When a block input has no source, or two blocks share an output
        name.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> plant = ftc.create_plant_iosystem(model, D=[0, 0, 0, 0, 1.0],
    ...     sensors=['V', 'gamma', 'h', 'alpha', 'q'])
    >>> sensors = plant.ftc.sensors
    >>> sens = ftc.create_sensor_iosystem(sensors)
    >>> ref = ftc.create_reference_iosystem(
    ...     np.zeros(5), [f"yd_{s}" for s in sensors])
    >>> dist = ftc.create_disturbance_iosystem(lambda t: 0.0)
    >>> nom = design.nominal_controller(model, active=0.0)
    >>> ctrl = ftc.create_fuzzy_controller_iosystem(model, nom)
    >>> loop = ftc.create_ftc_loop(plant, sens, ctrl, disturbance=dist,
    ...                            reference=ref)
    >>> loop.nstates, loop.external
    (15, [])
    """
    given = dict(plant=plant, sensors=sensors, disturbance=disturbance,
                 reference=reference, detector=detector, isolation=isolation,
                 estimator=estimator, pi_observer=pi_observer,
                 controller=controller)
    blocks = {k: v for k, v in given.items() if v is not None}
    syslist = list(blocks.values()) + list(extra)
    for blk in syslist:
        if not isinstance(blk, ct.InputOutputSystem):
            raise TypeError(f"block {blk!r} is not a python-control system")
    outputs = {}
    for blk in syslist:
        for sig in blk.output_labels:
            if sig in outputs:
                raise ValueError(f"output {sig!r} is produced by both "
                                 f"{outputs[sig]!r} and {blk.name!r}")
            outputs[sig] = blk.name
    external = [s for s in sensors.input_labels if s not in outputs]
    for blk in syslist:
        for sig in blk.input_labels:
            if sig not in outputs and not (blk is sensors and
                                           sig in external):
                raise ValueError(f"input {sig!r} of block {blk.name!r} has "
                                 f"no source")
    names = list(outputs)
    loop = ct.interconnect(syslist, inplist=external, outlist=names,
                           inputs=external, outputs=names, name=name,
                           check_unused=False)
    loop.blocks = blocks
    loop.external = external
    return loop


def initial_state(loop: ct.InterconnectedSystem, x0: ArrayLike,
                  yd: ArrayLike | None = None) -> NDArray[np.float64]:
    """Initial state of the loop: observers started at the plant's state.

    Each block's part is its declared ``initial_state(x0, y0, yd)``
    (`ftc.protocol`), given the plant's state x0, the plant's output y0
    there and `yd`; zeros for a block that declares none.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `create_ftc_loop`.
    x0 : array_like
        Plant initial state.
    yd : array_like, optional
        Initial reference (the controller's derivative filter starts at
        the initial error, so the loop does not start with a kick).

    Returns
    -------
    ndarray
    """
    x0 = np.asarray(x0, dtype=float)
    plant = loop.blocks['plant']
    y0 = plant.output(0.0, x0, np.zeros(plant.ninputs))
    parts = []
    for blk in loop.syslist:
        if blk is plant:
            parts.append(x0)
        elif blk.nstates:
            init = block_info(blk).initial_state
            parts.append(np.zeros(blk.nstates) if init is None else
                         init(x0, y0, yd))
    X0 = np.concatenate(parts)
    if X0.size != loop.nstates:
        raise ValueError(f"initial state has {X0.size} entries, the loop has "
                         f"{loop.nstates} states")
    return X0
