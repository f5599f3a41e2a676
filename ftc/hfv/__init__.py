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
    ``results.json``, the figures, ``report.html`` and the exports
    (``designs.npz``, ``designs.json``, ``timeseries.parquet``) of a run.
campaign
    Monte Carlo campaigns: case distributions (TOML specs), designs solved
    once, parallel and resumable runs on a process pool or Dask, the
    minimum detectable fault.
campaign_report
    A campaign's statistics, ``summary.json`` and ``campaign.html``.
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
    if name in ('write_outputs', 'write_exports', 'make_figures'):
        from . import report
        return getattr(report, name)
    # Campaigns need pandas, tqdm and (for Dask) distributed: on first use.
    if name in ('campaign', 'campaign_report'):
        import importlib
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module 'ftc.hfv' has no attribute {name!r}")
