"""The IT2 T-S fuzzy system as a python-control I/O system.

The global model blends the rules' local models with normalised grades
``h_i(x)`` (see `fuzzyt2.reduction`)::

    dx/dt = sum_i h_i(x) [A_i x + B_i u + a_i + g_i(x, t)]
            + sigma(t) (A_s x + B_s u)
    y     = sum_i h_i(x) [C_i x + D_i u + c_i]

(the paper's eqs. 7 and 10 without faults and disturbances, which enter as
separate blocks).  `IT2TSSystem` is a `control.NonlinearIOSystem`, so it
simulates with `control.input_output_response` and connects by signal
names with `control.interconnect`.

Blocks that run the model (observers, controllers, the sampled stack) read
it through read-only views: `IT2TSSystem.rule_matrices` and
`IT2TSSystem.output_matrices` (the per-rule ``[A_i | B_i | a_i]`` and
``[C_i | D_i | c_i]``), `IT2TSSystem.structure_matrices`,
`IT2TSSystem.common_output_matrix`, `IT2TSSystem.nonlinear_terms` and
`IT2TSSystem.premises`, and evaluate it with `IT2TSSystem.fast_dynamics`,
`IT2TSSystem.fast_output` and `IT2TSSystem.activation`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Union

import copy
from collections import namedtuple

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import finite_scalar, unique_names, vector_length
from .grades import GradeEngine
from .reduction import Pair, bmm_grades, km_bounds, weighted_grades
from .rules import Rule
from .structure import VariableStructure

#: Weights v_i of the lower firing strengths (see `it2ts`).
Weights = Union[float, Sequence[float],
                Callable[[NDArray[np.float64]], ArrayLike],
                Sequence[Callable[[NDArray[np.float64]], ArrayLike]]]
#: Signal names or a count (python-control's convention).
Signals = Union[int, str, Sequence[str], None]

__all__ = ['IT2TSSystem', 'it2ts', 'BlendedModel', 'StructureTerms']

BlendedModel = namedtuple('BlendedModel', ['A', 'B', 'C', 'D', 'a', 'c'])
BlendedModel.__doc__ = """Matrices of the blended model at one point.

``dx/dt = A x + B u + a`` and ``y = C x + D u + c``, nonlinear terms g_i
excluded.

Parameters
----------
A, B, C, D : ndarray
    Blended state, input, output and feedthrough matrices.
a, c : ndarray
    Blended affine terms of the state and output equations.
"""

StructureTerms = namedtuple('StructureTerms', ['A', 'B', 'a'])
StructureTerms.__doc__ = """Variable-structure terms as the rules see them.

``sigma(t) (A x + B u + a)`` is added to the state equation, with B sized
for the control inputs (`IT2TSSystem.ncontrols`); all zero for a model
without variable structure.

Parameters
----------
A : ndarray, shape (n, n)
B : ndarray, shape (n, m)
a : ndarray, shape (n,)
"""

_REDUCTIONS = ('weighted', 'nie-tan', 'bmm')


def _readonly(a):
    """A view of `a` that cannot be written through (the model's own
    arrays are shared with its callers, not copied)."""
    view = a.view()
    view.flags.writeable = False
    return view


def _labels(spec, count, default, argname):
    """Signal names from an int, a list of names or None."""
    if spec is None or isinstance(spec, (int, np.integer)):
        if spec is not None and spec != count:
            raise ct.ControlDimension(
                f"'{argname}' = {spec} does not match the rules' size "
                f"{count}")
        return [f"{default}[{i}]" for i in range(count)]
    if isinstance(spec, str):
        spec = [spec]
    names = list(spec)
    if len(names) != count:
        raise ct.ControlDimension(
            f"'{argname}' has {len(names)} names, the rules have {count}")
    for nm in names:
        if not isinstance(nm, str) or '.' in nm:
            raise ValueError(
                f"'{argname}': signal name {nm!r} must be a string without "
                f"'.'")
    return unique_names(names, argname, what='signal name')


class IT2TSSystem(ct.NonlinearIOSystem):
    """Interval type-2 Takagi-Sugeno fuzzy system.

    Use the factory `it2ts` to create one; the constructor takes the same
    arguments.

    Parameters
    ----------
    rules, reduction, weights, bmm_weight, structure, states, inputs, \
outputs, name, params
        As in `it2ts`.

    Attributes
    ----------
    rules : list of Rule
    nrules : int
    structure : VariableStructure or None
    reduction : str
        One of ``'weighted'`` (eqs. 8-9), ``'nie-tan'``, ``'bmm'``.
    lipschitz : ndarray, shape (nrules,)
        Declared Lipschitz constants mu_i of the rules' nonlinear terms.

    See Also
    --------
    it2ts
    """

    def __init__(self, rules: Sequence[Rule], reduction: str = 'weighted',
                 weights: Weights = 0.5, bmm_weight: float = 0.5,
                 structure: VariableStructure | None = None,
                 states: Signals = None, inputs: Signals = None,
                 outputs: Signals = None, name: str | None = None,
                 params: Mapping[str, Any] | None = None) -> None:
        self.rules = self._check_rules(rules)
        first = self.rules[0]
        n, m, p = first.nstates, first.ninputs, first.noutputs
        if reduction not in _REDUCTIONS:
            raise ValueError(
                f"'reduction' must be one of {_REDUCTIONS}, got "
                f"{reduction!r}")
        self.reduction = reduction
        self.bmm_weight = finite_scalar(bmm_weight, 'bmm_weight',
                                        unit_interval=True)
        self._weights = self._check_weights(weights)

        if structure is not None:
            if not isinstance(structure, VariableStructure):
                raise TypeError("'structure' must be a VariableStructure")
            if structure.A_s.shape != (n, n):
                raise ct.ControlDimension(
                    f"'structure': A_s has shape {structure.A_s.shape}, the "
                    f"rules have {n} states")
            self._A_s, self._B_s = structure.A_s, structure.B_for(m)
        self.structure = structure

        state_names = _labels(states, n, 'x', 'states')
        input_names = _labels(inputs, m, 'u', 'inputs')
        if structure is not None and structure.signal is not None:
            if structure.signal in input_names:
                raise ValueError(
                    f"'structure': signal {structure.signal!r} is already "
                    f"an input name")
            input_names = input_names + [structure.signal]
        output_names = _labels(outputs, p, 'y', 'outputs')

        self._premise = [self._resolve_premise(rule, state_names)
                         for rule in self.rules]
        self._probe_premises(n)
        self._grade_engine = GradeEngine(
            self._premise, reduction, self._const_weights, self.bmm_weight,
            self.normalized)
        # The hot path (every evaluation of every block): one lookup.
        self._fast_grades = self._grade_engine.at_state
        # Stacked [A_i | B_i | a_i] and [C_i | D_i | c_i]: one product per
        # evaluation instead of one per rule.
        self._M = np.stack([np.hstack([r.A, r.B, r.a[:, None]])
                            for r in self.rules])
        self._N = np.stack([np.hstack([r.C, r.D, r.c[:, None]])
                            for r in self.rules])
        self._Mflat = self._M.reshape(len(self.rules), -1)
        self._Nflat = self._N.reshape(len(self.rules), -1)
        self._Mshape, self._Nshape = self._M.shape[1:], self._N.shape[1:]
        # The usual case: one output map for every rule (often y = C x),
        # which needs no grades at all.
        same = all(np.array_equal(Ni, self._N[0]) for Ni in self._N)
        self._C_common = None
        self._N_common = self._N[0] if same else None
        if same and not np.any(self._N[0][:, self.rules[0].C.shape[1]:]):
            self._C_common = self.rules[0].C
        self._g = tuple((i, r.g) for i, r in enumerate(self.rules)
                        if r.g is not None)
        self._nu = m
        self.lipschitz = np.array([r.lipschitz for r in self.rules])

        super().__init__(
            self.fast_dynamics, self.fast_output, params=params,
            states=state_names, inputs=input_names, outputs=output_names,
            name=name)

    # -- construction checks ------------------------------------------------
    @staticmethod
    def _check_rules(rules):
        if isinstance(rules, Rule):
            rules = [rules]
        try:
            rules = list(rules)
        except TypeError as exc:
            raise TypeError("'rules' must be a sequence of Rule") from exc
        if not rules:
            raise ValueError("'rules' is empty: give at least one Rule")
        for k, rule in enumerate(rules):
            if not isinstance(rule, Rule):
                raise TypeError(
                    f"'rules'[{k}] must be a Rule, got {type(rule).__name__}")
        names = [r.name for r in rules]
        for k, rule in enumerate(rules):
            if getattr(rule, '_named', True) and names.count(rule.name) > 1:
                first = names.index(rule.name)
                raise ValueError(
                    f"'rules': rule name {rule.name!r} is given to rules "
                    f"{first} and {names.index(rule.name, first + 1)}; "
                    f"rule names must be unique")
        if len(set(names)) != len(names):
            # Unnamed rules get their position as name, on copies: the
            # caller's Rule objects keep theirs.
            for k, rule in enumerate(rules):
                if names.count(rule.name) > 1:
                    rules[k] = copy.copy(rule)
                    rules[k].name = f"{rule.name}{k + 1}"
        first = rules[0]
        for rule in rules[1:]:
            for attr, size in (('nstates', 'states'), ('ninputs', 'inputs'),
                               ('noutputs', 'outputs')):
                if getattr(rule, attr) != getattr(first, attr):
                    raise ct.ControlDimension(
                        f"rule '{rule.name}' has {getattr(rule, attr)} "
                        f"{size}, rule '{first.name}' has "
                        f"{getattr(first, attr)}")
        return rules

    def _check_weights(self, weights):
        r = len(self.rules)
        items = list(weights) if isinstance(weights, (list, tuple)) or (
            isinstance(weights, np.ndarray) and weights.ndim > 0) \
            else [weights] * r
        if len(items) != r:
            raise ValueError(
                f"'weights' has {len(items)} entries, there are {r} rules")
        for rule, v in zip(self.rules, items):
            if callable(v):
                continue
            try:
                val = float(v)
            except (TypeError, ValueError) as exc:
                raise TypeError(
                    f"'weights': weight of rule '{rule.name}' must be a "
                    f"number or a callable v(x)") from exc
            if not 0 <= val <= 1:
                raise ValueError(
                    f"'weights': weight of rule '{rule.name}' is {val}, it "
                    f"must lie in [0, 1]")
        if not any(callable(v) for v in items):
            const = np.array(items, dtype=float)
            self._const_weights = [float(c) for c in const]
            return lambda x: const
        self._const_weights = None

        def weights_at(x):
            shape = np.shape(x)[:-1]
            cols = [np.broadcast_to(np.asarray(v(x) if callable(v) else v,
                                               dtype=float), shape)
                    for v in items]
            return np.stack(cols, axis=-1)
        return weights_at

    @staticmethod
    def _resolve_premise(rule, state_names):
        resolved = []
        for var, fset in rule.premise:
            if isinstance(var, str):
                if var not in state_names:
                    raise ValueError(
                        f"rule '{rule.name}': premise variable {var!r} is not "
                        f"a state; states are {state_names}")
                resolved.append((state_names.index(var), fset))
            elif isinstance(var, (int, np.integer)):
                if not 0 <= var < len(state_names):
                    raise ValueError(
                        f"rule '{rule.name}': premise variable index {var} "
                        f"is out of range for {len(state_names)} states")
                resolved.append((int(var), fset))
            else:
                resolved.append((var, fset))
        return resolved

    def _probe_premises(self, n):
        """Call every premise function once, on zero states, and refuse a
        wrong result shape here rather than deep in a simulation."""
        for rule, premise in zip(self.rules, self._premise):
            for var, _ in premise:
                if isinstance(var, int):
                    continue
                for x in (np.zeros(n), np.zeros((2, n))):
                    try:
                        with np.errstate(all='ignore'):
                            z = var(x)
                    except Exception:       # noqa: BLE001 - judged later
                        break
                    self._check_premise_value(rule, var, z, x.shape[:-1])

    @staticmethod
    def _check_premise_value(rule, var, z, shape):
        got = np.shape(z)
        if got != shape and not (shape == () and got in ((1,), (1, 1))):
            name = getattr(var, '__name__', repr(var))
            raise ValueError(
                f"rule '{rule.name}': premise function {name} returns shape "
                f"{got} for states of shape {shape + (None,)}; it must "
                f"return one value per state, shape {shape}")

    def _checked_x(self, x, argname='x'):
        # The blocks call grades at every evaluation: the common case
        # costs one conversion and one comparison; messages only on error.
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is not None and arr.ndim and arr.shape[-1] == self.nstates:
            return arr
        return vector_length(x, self.nstates, argname,
                             owner=f"system '{self.name}'")

    def _checked_u(self, u, argname='u'):
        return vector_length(u, self.ninputs, argname,
                             owner=f"system '{self.name}'").reshape(-1)

    def dynamics(
            self, t: float, x: ArrayLike, u: ArrayLike,
            params: Mapping[str, Any] | None = None) -> NDArray[np.float64]:
        """State derivative at (t, x, u); x and u are checked against the
        model's sizes (see `control.NonlinearIOSystem.dynamics`)."""
        x = self._checked_x(np.reshape(x, -1) if np.ndim(x) > 1 else x)
        return super().dynamics(t, x, self._checked_u(u), params)

    def output(self, t: float, x: ArrayLike, u: ArrayLike,
               params: Mapping[str, Any] | None = None) -> NDArray[np.float64]:
        """Outputs at (t, x, u); x and u are checked against the model's
        sizes (see `control.NonlinearIOSystem.output`)."""
        x = self._checked_x(np.reshape(x, -1) if np.ndim(x) > 1 else x)
        return super().output(t, x, self._checked_u(u), params)

    # -- grades ---------------------------------------------------------------
    def firing(
            self,
            x: ArrayLike) -> Pair:
        """Lower and upper firing strengths (product t-norm, eq. 6).

        Parameters
        ----------
        x : array_like, shape (n,) or (..., n)

        Returns
        -------
        w_low, w_up : ndarray, shape (r,) or (..., r)
        """
        x = self._checked_x(x)
        shape = x.shape[:-1]
        lows, ups = [], []
        for rule, premise in zip(self.rules, self._premise):
            w_low = np.ones(shape)
            w_up = np.ones(shape)
            for var, fset in premise:
                if isinstance(var, int):
                    z = x[..., var]
                else:
                    z = var(x)
                    self._check_premise_value(rule, var, z, shape)
                lo, up = fset(z)
                w_low = w_low * lo
                w_up = w_up * up
            lows.append(w_low)
            ups.append(w_up)
        return np.stack(lows, axis=-1), np.stack(ups, axis=-1)

    def normalized(
            self,
            x: ArrayLike) -> Pair:
        """Lower and upper normalised grades ``phi_low``, ``phi_up``.

        Their sum ``phi_low + phi_up`` is the grade vector of `grades`.
        """
        w_low, w_up = self.firing(x)
        if self.reduction == 'bmm':
            return bmm_grades(w_low, w_up, self.bmm_weight)
        v = 0.5 if self.reduction == 'nie-tan' else self._weights(
            np.asarray(x, dtype=float))
        return weighted_grades(w_low, w_up, v)

    def grades(self, x: ArrayLike, t: float = 0) -> NDArray[np.float64]:
        """Normalised grades ``h_i = phi_low,i + phi_up,i`` at state `x`.

        Parameters
        ----------
        x : array_like, shape (n,) or (..., n)
            State(s) at which to evaluate the premises.
        t : float, optional
            Accepted for symmetry with the system callbacks; the grades of
            this class depend on the state only.

        Returns
        -------
        h : ndarray, shape (r,) or (..., r)
            Nonnegative, summing to 1 over the last axis.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> h = sys.grades([0, -0.5, 0, 0, 0])
        >>> np.round(h, 6)
        array([1., 0.])
        """
        x = self._checked_x(x)
        if x.ndim == 1:
            return self._fast_grades(x)
        if x.ndim == 2 and self._grade_engine.takes_rows:
            return self._grade_engine.at_rows(x)
        lo, up = self.normalized(x)
        return lo + up

    # -- blended model -------------------------------------------------------
    def activation(self, t: float, u: ArrayLike,
                   params: Mapping[str, Any] | None) -> float:
        """Activation sigma of the variable structure at (t, u).

        The value of the scheduling signal (the input after the controls),
        or 0/1 from the switch time, which ``params['switch_time']``
        overrides; 0 without variable structure.

        Parameters
        ----------
        t : float
        u : array_like
            The model's inputs (controls, then a scheduling signal).
        params : dict or None
            The parameters the system is evaluated with.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
        >>> sys.activation(19.0, [0, 0], {}), sys.activation(
        ...     19.0, [0, 0], {'switch_time': 10.0})
        (0.0, 1.0)
        """
        if self.structure is None:
            return 0.0
        if self.structure.signal is not None:
            return float(u[self._nu])
        return self.structure.activation(
            t, switch_time=params.get('switch_time'))

    def fast_dynamics(self, t: float, x: NDArray[np.float64],
                      u: NDArray[np.float64], params: Mapping[str, Any],
                      h: NDArray[np.float64] | None = None
                      ) -> NDArray[np.float64]:
        """Right-hand side at one state, without argument checks.

        The function python-control calls (``updfcn``); a block that
        already holds the grades at x passes them as `h` (an observer whose
        grades come from the measurements passes those).  `dynamics`
        checks its arguments first.

        Parameters
        ----------
        t : float
        x : ndarray, shape (n,)
        u : ndarray
            The model's inputs (controls, then a scheduling signal).
        params : dict
        h : ndarray, shape (r,), optional
            Grades to blend with (default: the grades at x).

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> x, u = np.full(5, 0.1), np.array([0.2, 0.0])
        >>> bool(np.array_equal(sys.fast_dynamics(0.0, x, u, {}),
        ...                     sys.dynamics(0.0, x, u)))
        True
        """
        h = self._fast_grades(x) if h is None else h
        z = np.concatenate([x, u[:self._nu], [1.0]])
        dx = (h @ self._Mflat).reshape(self._Mshape) @ z
        for i, g in self._g:
            dx = dx + h[i] * np.asarray(g(x, t), dtype=float)
        if self.structure is not None:
            s = self.activation(t, u, params)
            if s:
                dx = dx + s * (self._A_s @ x + self._B_s @ u[:self._nu] +
                               self.structure.a_s)
        return dx

    def fast_output(self, t: float, x: NDArray[np.float64],
                    u: NDArray[np.float64], params: Mapping[str, Any] | None,
                    h: NDArray[np.float64] | None = None
                    ) -> NDArray[np.float64]:
        """Outputs at one state, without argument checks (``outfcn``).

        Parameters
        ----------
        t : float
        x : ndarray, shape (n,)
        u : ndarray
        params : dict or None
            Not used (the outputs do not depend on the structure).
        h : ndarray, shape (r,), optional
            Grades to blend with, where the output maps differ by rule.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> sys.fast_output(0.0, np.arange(5.0), np.zeros(2), None)
        array([0., 1., 2., 3., 4.])
        """
        if self._C_common is not None:
            return self._C_common @ x
        if self._N_common is not None:
            return self._N_common @ np.concatenate([x, u[:self._nu], [1.0]])
        h = self._fast_grades(x) if h is None else h
        z = np.concatenate([x, u[:self._nu], [1.0]])
        return (h @ self._Nflat).reshape(self._Nshape) @ z

    def batch_dynamics(self, t: float, X: ArrayLike, u: ArrayLike,
                       params: Mapping[str, Any] | None = None,
                       h: ArrayLike | None = None) -> NDArray[np.float64]:
        """Right-hand side at many states X (N, n) for one input u.

        Used by blocks that run several copies of the model at once (an
        observer bank); ``h`` may pass grades already computed at X.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
        >>> X = np.random.default_rng(0).normal(size=(3, 5))
        >>> u = np.array([0.1, -0.2])
        >>> batch = sys.batch_dynamics(25.0, X, u)
        >>> bool(np.allclose(batch[1], sys.dynamics(25.0, X[1], u)))
        True
        """
        X = self._checked_x(X, 'X')
        params = self._current_params if params is None else params
        h = self.grades(X) if h is None else h
        uu = np.asarray(u, dtype=float)
        z = np.concatenate([uu[:self._nu], [1.0]])
        # sum_i h_i (A_i x + [B_i a_i] z), for every row of X at once.
        blend = (h @ self._Mflat).reshape((X.shape[0],) + self._Mshape)
        Z = np.concatenate([X, np.broadcast_to(z, (X.shape[0], z.size))],
                           axis=1)
        dx = np.matmul(blend, Z[:, :, None])[:, :, 0]
        for i, g in self._g:
            gv = np.asarray(g(X, t), dtype=float)
            if gv.shape != X.shape:
                gv = np.stack([np.asarray(g(x, t), dtype=float) for x in X])
            dx = dx + h[:, i:i + 1] * gv
        if self.structure is not None:
            sig = self.activation(t, uu, params)
            if sig:
                dx = dx + sig * (X @ self._A_s.T + self._B_s @ uu[:self._nu]
                                 + self.structure.a_s)
        return dx

    def batch_output(self, X: ArrayLike, u: ArrayLike,
                     h: ArrayLike | None = None) -> NDArray[np.float64]:
        """Outputs at many states X (N, n) for one input u."""
        X = self._checked_x(X, 'X')
        h = self.grades(X) if h is None else h
        z = np.concatenate([np.asarray(u, dtype=float)[:self._nu], [1.0]])
        blend = (h @ self._Nflat).reshape((X.shape[0],) + self._Nshape)
        Z = np.concatenate([X, np.broadcast_to(z, (X.shape[0], z.size))],
                           axis=1)
        return np.matmul(blend, Z[:, :, None])[:, :, 0]

    def blended(self, x: ArrayLike, t: float = 0,
                active: float | None = None) -> BlendedModel:
        """Blended matrices at state `x` and time `t`.

        Parameters
        ----------
        x : array_like, shape (n,)
        t : float, optional
            Time at which the variable structure is evaluated.
        active : float, optional
            Activation of the variable structure; by default from the
            switch time (0 for a signal-scheduled structure).

        Returns
        -------
        BlendedModel
            Named tuple (A, B, C, D, a, c); g_i terms are not included.
        """
        x = self._checked_x(x)
        if x.ndim != 1:
            raise ValueError(f"system '{self.name}': 'x' must be one state "
                             f"of {self.nstates} entries, got shape "
                             f"{x.shape}")
        h = self.grades(x, t)
        n, m = self.nstates, self._nu
        M = np.tensordot(h, self._M, axes=1)
        N = np.tensordot(h, self._N, axes=1)
        A, B = M[:, :n].copy(), M[:, n:n + m].copy()
        s = self._scheduled(t, active)
        if s:
            A += s * self._A_s
            B += s * self._B_s
        a = M[:, -1] + (s * self.structure.a_s if s else 0.0)
        return BlendedModel(A, B, N[:, :n], N[:, n:n + m], a, N[:, -1])

    def _scheduled(self, t, active):
        if self.structure is None:
            return 0.0
        if active is not None:
            return float(active)
        if self.structure.signal is not None:
            return 0.0
        return self.structure.activation(
            t, switch_time=self.params.get('switch_time'))

    def local_models(self, active: float = 0.0) -> list[ct.StateSpace]:
        """Local linear models of the rules as `control.StateSpace`.

        Parameters
        ----------
        active : float, optional
            Activation of the variable structure included in each model
            (0: ``(A_i, B_i)``; 1: ``(A_i + A_s, B_i + B_s)``).  Affine terms
            a_i, c_i and nonlinear terms g_i are not part of the models.

        Returns
        -------
        list of control.StateSpace
            Named ``<system>_<rule>`` with the system's signal names.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> [m.name for m in sys.local_models()]
        ['paper_R1', 'paper_R2']
        """
        models = []
        inputs = self.input_labels[:self._nu]
        for rule in self.rules:
            A, B = rule.A, rule.B
            if self.structure is not None and active:
                A = A + active * self._A_s
                B = B + active * self._B_s
            models.append(ct.ss(
                A, B, rule.C, rule.D, states=self.state_labels,
                inputs=inputs, outputs=self.output_labels,
                name=f"{self.name}_{rule.name}"))
        return models

    def output_bounds(
            self, x: ArrayLike,
            u: ArrayLike | None = None) -> Pair:
        """Karnik-Mendel interval of each output at `(x, u)`.

        The interval is the range of ``sum w_i y_i / sum w_i`` over firing
        strengths between the lower and upper ones; every admissible choice
        of weights v_i gives an output inside it.

        Returns
        -------
        y_l, y_r : ndarray, shape (p,)
        """
        x = self._checked_x(x)
        u = np.zeros(self._nu) if u is None else vector_length(
            u, self._nu, 'u', owner=f"system '{self.name}'")
        z = np.concatenate([x, u[:self._nu], [1.0]])
        y_rules = (self._N @ z).T          # (p, r)
        w_low, w_up = self.firing(x)
        return km_bounds(y_rules, w_low, w_up)

    @property
    def nrules(self) -> int:
        """Number of rules."""
        return len(self.rules)

    # -- read-only views of the rules, for blocks that run the model ---------
    @property
    def ncontrols(self) -> int:
        """Number of control inputs u: the inputs without the structure's
        scheduling signal (the columns of every B_i)."""
        return self._nu

    @property
    def rule_matrices(self) -> NDArray[np.float64]:
        """The rules' state equations stacked, ``[A_i | B_i | a_i]``.

        Shape (r, n, n + m + 1) with m = `ncontrols`: rule i's right-hand
        side is ``rule_matrices[i] @ [x; u; 1]`` (g_i and the variable
        structure aside).  A read-only view.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> M = sys.rule_matrices
        >>> M.shape, bool(np.array_equal(M[1, :, :5], sys.rules[1].A))
        ((2, 5, 8), True)
        """
        return _readonly(self._M)

    @property
    def output_matrices(self) -> NDArray[np.float64]:
        """The rules' output maps stacked, ``[C_i | D_i | c_i]``.

        Shape (r, p, n + m + 1): rule i's output is
        ``output_matrices[i] @ [x; u; 1]``.  A read-only view.

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> sys.output_matrices.shape
        (2, 5, 8)
        """
        return _readonly(self._N)

    @property
    def common_output_matrix(self) -> NDArray[np.float64] | None:
        """C when every rule's output is ``y = C x`` (no D_i, no c_i), else
        None: the outputs then need no grades (read-only).

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> bool(np.array_equal(sys.common_output_matrix, np.eye(5)))
        True
        """
        return None if self._C_common is None else _readonly(self._C_common)

    @property
    def structure_matrices(self) -> StructureTerms:
        """The variable-structure terms ``(A_s, B_s, a_s)``, B_s sized for
        the controls; zeros without variable structure (read-only).

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
        >>> [m.shape for m in sys.structure_matrices]
        [(5, 5), (5, 2), (5,)]
        """
        n, m = self.nstates, self._nu
        if self.structure is None:
            terms = np.zeros((n, n)), np.zeros((n, m)), np.zeros(n)
        else:
            terms = self._A_s, self._B_s, self.structure.a_s
        return StructureTerms(*(_readonly(a) for a in terms))

    @property
    def nonlinear_terms(self) -> tuple[tuple[int, Callable[..., Any]], ...]:
        """``(i, g_i)`` for every rule i with a nonlinear term g_i(x, t).

        Examples
        --------
        >>> fuzzyt2.examples.paper_two_rule_system().nonlinear_terms
        ()
        """
        return self._g

    @property
    def premises(self) -> tuple[tuple[tuple[Any, Any], ...], ...]:
        """Per rule, its premise as ``(variable, set)`` pairs, the variable
        resolved to a state index (or the premise function of the rule).

        Examples
        --------
        >>> sys = fuzzyt2.examples.paper_two_rule_system()
        >>> [[var for var, _ in rule] for rule in sys.premises]
        [[1], [1]]
        """
        return tuple(tuple(premise) for premise in self._premise)

    @property
    def event_times(self) -> list[float]:
        """Times at which the model switches (for splitting simulations)."""
        if self.structure is None or self.structure.signal is not None:
            return []
        return [self.params.get('switch_time', self.structure.switch_time)]

    def __str__(self):
        text = super().__str__()
        lines = [f"Rules ({self.reduction} type reduction):"]
        lines += [f"  {rule!r}" for rule in self.rules]
        if self.structure is not None:
            lines.append(f"Structure: {self.structure!r}")
        return text + "\n" + "\n".join(lines)


def it2ts(rules: Sequence[Rule], *, reduction: str = 'weighted',
          weights: Weights = 0.5, bmm_weight: float = 0.5,
          structure: VariableStructure | None = None, states: Signals = None,
          inputs: Signals = None, outputs: Signals = None,
          name: str | None = None,
          params: Mapping[str, Any] | None = None) -> IT2TSSystem:
    """Create an interval type-2 T-S fuzzy I/O system.

    Parameters
    ----------
    rules : sequence of Rule
        Rules of equal state, input and output sizes.
    reduction : {'weighted', 'nie-tan', 'bmm'}, optional
        How lower and upper firing strengths become grades:
        ``'weighted'`` is the paper's eqs. (8)-(9) with `weights`;
        ``'nie-tan'`` is the same with v = 1/2; ``'bmm'`` is
        Begian-Melek-Mendel with `bmm_weight`.
    weights : float, sequence or callable, optional
        Weights v_i in [0, 1] of the lower firing strengths: one number for
        all rules, one per rule, or callables ``v(x)`` (vectorised over
        leading axes of x).  Default 0.5.
    bmm_weight : float, optional
        Weight m of the lower model in BMM reduction.
    structure : VariableStructure, optional
        Terms A_s, B_s added to every rule while active.  A signal-scheduled
        structure appends its signal to the inputs.
    states, inputs, outputs : int or list of str, optional
        Signal names (python-control convention); defaults ``x[i]``,
        ``u[i]``, ``y[i]``.
    name : str, optional
        System name.
    params : dict, optional
        Parameter defaults.  ``switch_time`` overrides the structure's
        switch time.

    Returns
    -------
    IT2TSSystem

    Raises
    ------
    ValueError, TypeError, control.ControlDimension
        For an empty rule list, rules of different sizes, premise
        variables that are not states, weights outside [0, 1] or
        malformed signal names; all before any simulation.

    Examples
    --------
    A two-rule system on the flight-path angle, as in the paper:

    >>> near = fuzzyt2.GaussianUncertainStd.from_widths(-0.5, 0.36, 0.44)
    >>> far = fuzzyt2.Complement(near)
    >>> A1, A2 = -np.eye(2), -2 * np.eye(2)
    >>> B, C = np.eye(2), np.eye(2)
    >>> sys = fuzzyt2.it2ts(
    ...     [fuzzyt2.Rule({'gamma': near}, A1, B, C, name='R1'),
    ...      fuzzyt2.Rule({'gamma': far}, A2, B, C, name='R2')],
    ...     states=['V', 'gamma'], inputs=['u1', 'u2'],
    ...     outputs=['yV', 'ygamma'], name='plant')

    Both rules scale the state alike, so the direction of x is kept while
    its size decays between exp(-2 t) and exp(-t):

    >>> resp = ct.input_output_response(sys, [0, 1], 0, X0=[1, -0.5])
    >>> yV, ygamma = resp.outputs[:, -1]
    >>> round(float(ygamma / yV), 9), bool(np.exp(-2) < yV < np.exp(-1))
    (-0.5, True)
    """
    return IT2TSSystem(rules, reduction=reduction, weights=weights,
                       bmm_weight=bmm_weight, structure=structure,
                       states=states, inputs=inputs, outputs=outputs,
                       name=name, params=params)
