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
    Conditions written once, solved with PICOS and verified with numpy;
    `DesignResult` and the errors of a failed design.
models
    Rule matrices (vertices) from a fuzzy system.
pdc
    Quadratic stability, PDC (basic, relaxed, decay rate) and H-infinity.
mfd
    Membership-function-dependent conditions for IT2 models.
nominal
    Theorem 1: the nominal variable-structure controller.
observer
    Theorem 2 (the detection observer) and the isolation bank (eq. 51),
    unknown-input decoupling or attenuation of the disturbance.
descriptor
    The augmented descriptor (eqs. 57-60) Theorem 3 and the PI baseline
    share: U, V, C_au, scaling and the observable-part reduction.
theorem3
    Theorem 3: the adaptive augmented observer (the paper's block-diagonal
    form and the coupled form).
pi_baseline
    The PI observer with a constant-disturbance model.
compensation
    The FTC conditions, eqs. (99), (102) and (104).
thresholds
    Residual thresholds from fault-free bounds, and the fault signatures.
innovation
    The compensated residual of a fault estimator (its filtered
    innovation) and its fault-free bound.
analysis
    `diagnosability`: which sensor faults a bank can detect, isolate and
    estimate, before any synthesis, with unit-free numbers.
estimator_error
    `estimator_error`: how accurately a designed estimator follows its
    faults and the disturbance, predicted from its frozen error dynamics.
accuracy
    `estimation_bound`: how accurately a faulty set's biases can be
    estimated at all, a Cramer-Rao lower bound from the noise and the
    set's observability.
reach
    `estimation_reach`: the error of the best stationary linear
    estimator of a faulty set's faults of unknown shape.
method
    `method_designs`: the method's whole design set, keyed by faulty set.
"""

from .solver import *        # noqa: F401,F403
from .result import *        # noqa: F401,F403
from .lmi import *           # noqa: F401,F403
from .models import *        # noqa: F401,F403
from .pdc import *           # noqa: F401,F403
from .nominal import *       # noqa: F401,F403
from .observer import *      # noqa: F401,F403
from .descriptor import *    # noqa: F401,F403
from .theorem3 import *      # noqa: F401,F403
from .pi_baseline import *   # noqa: F401,F403
from .compensation import *  # noqa: F401,F403
from .thresholds import *    # noqa: F401,F403
from .innovation import *    # noqa: F401,F403
from .estimator_error import *  # noqa: F401,F403
from .error_envelope import *  # noqa: F401,F403
from .mfd import *           # noqa: F401,F403
from .method import *        # noqa: F401,F403
from .analysis import *      # noqa: F401,F403
from .accuracy import *      # noqa: F401,F403
from .reach import *         # noqa: F401,F403
