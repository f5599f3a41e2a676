"""The paper's case study: the winged-cone hypersonic vehicle of section 4.

This subpackage uses the generic blocks of `ftc` and the designs of
`design`; nothing in them imports it.

Modules
-------
vehicle
    The winged-cone longitudinal model (SI units), its trim and its IT2
    T-S model.
scenario
    Case-study scenario files (TOML) with a checked schema; the shipped
    ``paper``, ``nonlinear`` and ``uncertain``.
casestudy
    Models, the method's design set and both loops of a scenario, their
    simulation and figures of merit.
report
    ``results.json``, the figures and ``report.html`` of a run.
cli
    ``python -m ftc``.

Examples
--------
>>> from ftc import hfv
>>> hfv.SENSORS
('V', 'gamma', 'h', 'alpha', 'q')
"""

from .vehicle import *        # noqa: F401,F403
from .scenario import *       # noqa: F401,F403
from .casestudy import *      # noqa: F401,F403


def __getattr__(name):
    # The report needs jinja2 and matplotlib: imported on first use only.
    if name in ('write_outputs', 'make_figures'):
        from . import report
        return getattr(report, name)
    raise AttributeError(f"module 'ftc.hfv' has no attribute {name!r}")
