"""The LMI building blocks (`design.lipschitz_block`): a structured
Lipschitz term keeps its bound in any state units, checked by a sampled
S-procedure independent of the block's algebra."""

import numpy as np
import pytest

import design
import fuzzyt2
from design import InfeasibleDesignError
from ftc import hfv


def _without_maps(model):
    rules = [fuzzyt2.Rule(r.premise, r.A, r.B, r.C, r.D, a=r.a, c=r.c,
                          g=r.g, lipschitz=r.lipschitz, name=r.name)
             for r in model.rules]
    return fuzzyt2.it2ts(rules, structure=model.structure,
                         states=list(model.state_labels),
                         inputs=list(model.input_labels),
                         outputs=list(model.output_labels))


def test_structured_lipschitz_bound_survives_state_scaling():
    # The winged cone's curvature term: mu ~ 30 (m/s^2 per rad) on
    # (e_V, e_alpha').  Structured, it costs little in any units; as a
    # plain ||g~|| <= mu ||e|| it would couple every state at gain 30.
    model, _ = hfv.hfv_fuzzy_model(structure='derived', premise='speed',
                                   curvature=0.1)
    scale = hfv.casestudy.SIGNAL_SCALE
    kw = dict(decay=0.2, active=1.0, max_rate=10.0, state_scale=scale,
              output_scale=hfv.casestudy.RESIDUAL_SCALE)
    res = design.lipschitz_observer(model, **kw)
    assert all(c.ok for c in res.checks)
    with pytest.raises(InfeasibleDesignError, match="Lipschitz block"):
        design.lipschitz_observer(_without_maps(model), **kw)

    # Sampled S-procedure: for any e and any phi~ with |phi~| <= mu
    # |G e|, dV/dt = 2 e' P (A + H C) e + 2 e' P E phi~ < 0 in the solved
    # coordinates xs = S^-1 x (an independent check of the block's math).
    P, S = res.variables['P'], np.diag(scale)
    rng = np.random.default_rng(3)
    for i, rule in enumerate(model.rules):
        E, G = rule.lipschitz_map
        As = np.linalg.inv(S) @ (rule.A + model.structure.A_s) @ S
        Cs = np.diag(1 / hfv.casestudy.RESIDUAL_SCALE) @ rule.C @ S
        Acl = As + res.gains['H_solved'][i] @ Cs
        for _ in range(200):
            e = rng.normal(size=5)
            phi = rule.lipschitz * abs(G @ S @ e)[0] * rng.uniform(-1, 1)
            dV = 2 * e @ P @ Acl @ e + 2 * e @ P @ (np.linalg.inv(S) @ E
                                                    )[:, 0] * phi
            assert dV < 0
