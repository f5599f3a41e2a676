"""LMI-based design for IT2 T-S fuzzy systems, written with PICOS and solved
by Clarabel through this package's bridge (`ClarabelSolver`).

The paper's equations and where they live: docs/paper_map.md.

Every routine returns a `DesignResult` whose matrix inequalities have been
evaluated again with numpy at the returned values; a design whose solver
fails or whose values violate a condition raises `InfeasibleDesignError`.

Modules
-------
solver
    `ClarabelSolver`, PICOS's ``ad_hoc_solver`` bridge to Clarabel.
lmi, algebra, result
    Conditions written once, solved with PICOS and verified with numpy.
models
    Rule matrices from a fuzzy system.
pdc
    Quadratic stability, PDC (basic, relaxed, decay rate) and H-infinity.
analysis
    `diagnosability`: which sensor faults a bank can detect, isolate and
    estimate, before any synthesis, with unit-free numbers.
"""

from .solver import *        # noqa: F401,F403
from .result import *        # noqa: F401,F403
from .lmi import *           # noqa: F401,F403
from .models import *        # noqa: F401,F403
from .pdc import *           # noqa: F401,F403
from .nominal import *       # noqa: F401,F403
from .observer import *      # noqa: F401,F403
from .estimation import *    # noqa: F401,F403
from .compensation import *  # noqa: F401,F403
from .thresholds import *    # noqa: F401,F403
from .mfd import *           # noqa: F401,F403
from .method import *        # noqa: F401,F403
from .analysis import *      # noqa: F401,F403
