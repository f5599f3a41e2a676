"""Small example systems used by doctests, notebooks and tests.

`paper_sets` returns the paper's two membership functions on the flight-path
angle (section 4) in their valid order: the printed "lower" set of width
0.44 is the wider one, so lower and upper are swapped in the paper
(departure D16).  `paper_two_rule_system` puts them in front of two local
models.  Its default local models are a teaching example of the same
size as the paper's (5 states V, gamma, h, alpha, q; 2 inputs), not the
hypersonic vehicle: the case study in `ftc` derives those by linearisation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .rules import Rule
from .sets import Complement, GaussianUncertainStd
from .structure import VariableStructure
from .system import it2ts

from .sets import IT2Set
from .system import IT2TSSystem

__all__ = ['paper_sets', 'paper_two_rule_system', 'paper_structure',
           'STATES', 'INPUTS', 'OUTPUTS']

STATES = ['V', 'gamma', 'h', 'alpha', 'q']
INPUTS = ['de', 'dT']
OUTPUTS = ['y_V', 'y_gamma', 'y_h', 'y_alpha', 'y_q']


def paper_sets(centre: float = -0.5, narrow: float = 0.36,
               wide: float = 0.44) -> tuple[IT2Set, IT2Set]:
    """The paper's IT2 sets of rules 1 and 2, in the valid order.

    Rule 1: ``exp(-((z - c) / w)**2)`` with the narrow width as lower and
    the wide width as upper grade; rule 2 is its complement.

    Parameters
    ----------
    centre : float, optional
        Centre c of both Gaussians (rad of flight-path angle).
    narrow, wide : float, optional
        Widths w of the lower and of the upper grade of rule 1.

    Returns
    -------
    near, far : IT2Set

    Examples
    --------
    >>> near, far = fuzzyt2.examples.paper_sets()
    >>> lo, up = near(0.0)
    >>> bool(lo <= up)
    True
    """
    near = GaussianUncertainStd.from_widths(centre, narrow, wide, name='near')
    return near, Complement(near, name='far')


def paper_structure(switch_time: float = 20.0) -> VariableStructure:
    """The paper's literal variable-structure terms (departure D19).

    ``A_s = I_5`` and ``B_s`` with 0.5 at (V, de) and (h, dT), off before
    `switch_time` and on afterwards.

    Parameters
    ----------
    switch_time : float, optional
        Time (s) at which the variable structure is deployed.

    Returns
    -------
    VariableStructure

    Examples
    --------
    >>> vs = fuzzyt2.examples.paper_structure()
    >>> vs.B_s[[0, 2]]
    array([[0.5, 0. ],
           [0. , 0.5]])
    """
    B_s = np.zeros((5, 2))
    B_s[0, 0] = B_s[2, 1] = 0.5
    return VariableStructure(np.eye(5), B_s, switch_time=switch_time)


def _teaching_models():
    # A damped longitudinal chain V -> gamma -> h with a short-period pair
    # (alpha, q); rule 2 is the same airframe with weaker damping.
    A1 = np.array([[-0.5, -0.2, 0.0, 0.1, 0.0],
                   [0.02, -0.8, 0.0, 0.6, 0.0],
                   [0.0, 1.0, -0.05, 0.0, 0.0],
                   [-0.02, 0.8, 0.0, -1.2, 1.0],
                   [0.0, 0.0, 0.0, -4.0, -1.5]])
    A2 = A1.copy()
    A2[3, 3], A2[4, 4], A2[0, 0] = -0.8, -0.9, -0.3
    B = np.zeros((5, 2))
    B[4, 0], B[0, 1], B[3, 0] = 2.0, 1.0, 0.1
    return (A1, A2), (B, B)


def paper_two_rule_system(A: tuple[ArrayLike, ArrayLike] | None = None,
                          B: tuple[ArrayLike, ArrayLike] | None = None,
                          C: ArrayLike | None = None,
                          structure: VariableStructure | str | None = None,
                          name: str = 'paper', **kwargs: Any) -> IT2TSSystem:
    """Two-rule IT2 T-S system with the paper's premise and sets.

    Parameters
    ----------
    A, B : pair of array_like, optional
        Local model matrices of rules 1 and 2; a teaching model by default.
    C : array_like, optional
        Output matrix of both rules (identity: all five states measured).
    structure : VariableStructure or 'paper', optional
        Variable-structure terms; ``'paper'`` gives `paper_structure`.
    name : str, optional
    **kwargs
        Passed to `it2ts` (for example ``reduction`` or ``weights``).

    Returns
    -------
    IT2TSSystem

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> sys.nstates, sys.ninputs, sys.noutputs, sys.nrules
    (5, 2, 5, 2)
    """
    A_def, B_def = _teaching_models()
    A = A_def if A is None else A
    B = B_def if B is None else B
    C = np.eye(5) if C is None else C
    if isinstance(structure, str):
        if structure != 'paper':
            raise ValueError(
                f"'structure' must be a VariableStructure or 'paper', got "
                f"{structure!r}")
        structure = paper_structure()
    near, far = paper_sets()
    rules = [Rule({'gamma': near}, A[0], B[0], C, name='R1'),
             Rule({'gamma': far}, A[1], B[1], C, name='R2')]
    return it2ts(rules, structure=structure, states=STATES, inputs=INPUTS,
                 outputs=OUTPUTS, name=name, **kwargs)
