"""Fault diagnosis and fault-tolerant control blocks for python-control.

Every block is a python-control I/O system with named signals, built by a
``create_<thing>_iosystem`` function from a `design` result, and the blocks
connect through `control.interconnect` by those names.  What the toolbox
reads from a block beyond that (feedthrough, events, initial state, bulk
outputs, what the sampled form needs) each block declares in one attribute,
``block.ftc`` (`ftc.protocol`).

The paper's equations and where they live: docs/paper_map.md.

Modules
-------
protocol
    The block protocol: `BlockInfo`, `attach`, `block_info`.
sources
    Sensor faults, disturbance and reference sources, sampled noise.
plant
    The plant with its disturbance input.
residuals
    Residual evaluation (raw, low-pass, moving RMS).
detection
    The detection observer (eq. 30) with residual, threshold and alarm.
isolation
    The bank of isolation observers (eqs. 47-56) as one vectorised block.
estimation
    The adaptive augmented observer (eqs. 57-69, 90) and the PI baseline.
controllers
    The nominal (eqs. 13-14) and fault-tolerant (eqs. 91-94) controllers.
assembly, simulation
    The closed loop by interconnect, and its simulation (interconnect or
    the fused single-pass path), split at events.
sampled
    The diagnosis and control blocks in discrete time at a sample time
    (a `SampledStack`: a step function on arrays, its gains saved to
    ``.npz`` and JSON, and its python-control form).
fixedstep
    The sampled-data loop at a fixed step (compiled with numba when
    available), and thresholds floored for the sampling.
metrics
    Detection, isolation, estimation and tracking figures.
plotting
    Figures of a response as matplotlib Figures, without pyplot
    (`plot_diagnosis`); matplotlib is imported on first use.
examples
    A 4-sensor loop that can be checked by hand.
hfv
    The paper's case study (the winged-cone hypersonic vehicle, scenario
    files, report, command line); a subpackage that the modules above
    never import.
"""

from .protocol import *       # noqa: F401,F403
from .sources import *        # noqa: F401,F403
from .plant import *          # noqa: F401,F403
from .residuals import *      # noqa: F401,F403
from .detection import *      # noqa: F401,F403
from .isolation import *      # noqa: F401,F403
from .estimation import *     # noqa: F401,F403
from .controllers import *    # noqa: F401,F403
from .assembly import *       # noqa: F401,F403
from .simulation import *     # noqa: F401,F403
from .sampled import *        # noqa: F401,F403
from .fixedstep import *      # noqa: F401,F403
from .metrics import *        # noqa: F401,F403
from .plotting import *       # noqa: F401,F403
from . import examples        # noqa: F401
