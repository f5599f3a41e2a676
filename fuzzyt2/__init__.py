"""Interval type-2 Takagi-Sugeno fuzzy systems as python-control blocks.

The paper's equations and where they live: docs/paper_map.md.

Modules
-------
sets
    IT2 membership functions (lower and upper grades).
rules
    Rules: premise sets and a local affine model.
reduction
    Normalised grades (the paper's eqs. 8-9, Nie-Tan, BMM) and exact
    Karnik-Mendel bounds.
structure
    Variable-structure terms A_s, B_s and their schedule.
system
    `IT2TSSystem`, a `control.NonlinearIOSystem`, and its factory `it2ts`.
grades
    `GradeEngine`, the premises compiled once: the fast path of
    `IT2TSSystem.grades`.
construct
    Models from a nonlinear system: linearisation, sector nonlinearity,
    approximation-error and Lipschitz estimates.
examples
    The paper's sets and a two-rule teaching system.

``fuzzyt2`` depends on python-control, numpy and scipy only; ``design``
and ``ftc`` build on it.
"""

from .sets import *          # noqa: F401,F403
from .rules import *         # noqa: F401,F403
from .reduction import *     # noqa: F401,F403
from .structure import *     # noqa: F401,F403
from .grades import *        # noqa: F401,F403
from .system import *        # noqa: F401,F403
from .construct import *     # noqa: F401,F403
from . import examples       # noqa: F401

__version__ = '0.1.0'
