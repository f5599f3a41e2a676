"""The augmented descriptor of Theorem 3 and the PI baseline (eqs. 57-60).

The augmented state ``x_au = [x; fbar]`` stacks the plant state and the
coordinates of the output perturbation ``x_fw = F_au fbar`` (eqs. 57-58,
``fbar = [f; w]`` when ``F_au = [F F_w]`` has full column rank), with
``E = [I 0]`` and ``C_au = [C F_au]``.  ``W = [E; C_au]`` has full column
rank and ``[U V] = (W'W)^-1 W'`` satisfies ``U E + V C_au = I`` (eq. 60).

The paper prints ``C_au = [C I_5]``, that is ``F_au = I``: every sensor may
carry its own perturbation, so any state trajectory can be explained by
sensor faults and the state modes are unobservable (the error of x then
decays only as fast as the open-loop A_i).  Once isolation has fixed F, the
observer is built for ``F_au`` spanning ``[F F_w]``, as the paper's
least-squares form of eq. (60) implies; ``F=None`` keeps the literal
identity.

This module holds what both estimators share: the matrices, the
coordinates a design is solved in (`_Scaling`), the checked arguments
(`_setup`) and the observable-part reduction (`_reduction`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.linalg as la

from ._options import number
from .models import vertices
from .observer import observability
from .result import StructuralInfeasibilityError

__all__ = ['augmented_matrices']


def augmented_matrices(C: ArrayLike, F: ArrayLike | None = None
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                  NDArray[np.float64]]:
    """U, V and C_au of the augmented descriptor (eqs. 58-60).

    Parameters
    ----------
    C : array_like, shape (p, n)
    F : array_like, shape (p, k), optional
        Directions of the output perturbation (full column rank); the
        identity (the paper's literal ``C_au = [C I]``) by default.

    Returns
    -------
    U : ndarray, shape (n + k, n)
    V : ndarray, shape (n + k, p)
    C_au : ndarray, shape (p, n + k)

    Examples
    --------
    >>> C = np.eye(3)
    >>> F = np.array([[1.0], [0.0], [0.0]])
    >>> U, V, Cau = design.augmented_matrices(C, F)
    >>> E = np.hstack([np.eye(3), np.zeros((3, 1))])
    >>> bool(np.allclose(U @ E + V @ Cau, np.eye(4)))
    True
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    p, n = C.shape
    F = _directions(F, p)
    k = F.shape[1]
    Cau = np.hstack([C, F])
    W = np.vstack([np.hstack([np.eye(n), np.zeros((n, k))]), Cau])
    if np.linalg.matrix_rank(W) < n + k:
        raise ValueError("'F' must have full column rank (and its range "
                         "must not meet the range of C in a way that hides "
                         "the state): [E; C_au] is rank deficient")
    Wp = np.linalg.solve(W.T @ W, W.T)
    return Wp[:, :n], Wp[:, n:], Cau


def _directions(F, p):
    """F as a checked (p, k) array (the identity when None)."""
    F = np.eye(p) if F is None else np.atleast_2d(np.asarray(F, dtype=float))
    return _finite_rows(F, p, 'F')


def _finite_rows(M, rows, name):
    """`M` when finite with `rows` rows; a ValueError naming it otherwise."""
    if M.shape[0] != rows or not np.all(np.isfinite(M)):
        raise ValueError(f"'{name}' must be finite with {rows} rows, got "
                         f"shape {M.shape}")
    return M


def _activations(model, active):
    if active is None:
        has = getattr(model, 'structure', None) is not None
        return [0.0, 1.0] if has else [0.0]
    vals = [float(a) for a in np.atleast_1d(active)]
    if not vals:
        raise ValueError("'active' is empty")
    return vals


def _common_C(v):
    if v.C[0] is None:
        raise ValueError("'model' has no output matrices C_i")
    for name, c in zip(v.names, v.C):
        if not np.allclose(c, v.C[0]):
            raise ValueError(
                f"rule '{name}': the augmented observer needs the same C in "
                f"every rule (C measures sensors, eq. 5)")
    return v.C[0]


def _disturbance(D, n):
    D = np.asarray(D, dtype=float)
    if D.ndim < 2:
        D = D.reshape(-1, 1)
    return _finite_rows(D, n, 'D')


def _inverse_scale(output_scale, p):
    """``S_y^-1`` from optional output scales (identity when None)."""
    if output_scale is None:
        return np.eye(p)
    sy = np.asarray(output_scale, dtype=float).reshape(-1)
    if sy.size != p or not np.all(np.isfinite(sy)) or np.any(sy <= 0):
        raise ValueError(f"'output_scale' must be {p} positive numbers")
    return np.diag(1.0 / sy)


class _Scaling:
    """Coordinates a design is solved in, and the way back.

    With state scales s_x (and output scales s_y) the design runs on
    ``x = S_x xs``, ``y = S_y ys`` and ``fbar = S_f fs`` (s_f: the size of
    each perturbation direction in scaled outputs, so F_s has unit
    columns), i.e. ``x_au = T z`` with ``T = diag(S_x, S_f)``.  Without
    state scales everything is the identity and the outputs are scaled
    inside the laws only (the original behaviour).
    """

    def __init__(self, n, p, F, state_scale, output_scale):
        self.scaled = state_scale is not None
        k = F.shape[1]
        if not self.scaled:
            self.Sx = self.Sxi = np.eye(n)
            self.Sy = self.Syi = np.eye(p)
            self.Sfi = np.eye(k)
            self.law_Syi = _inverse_scale(output_scale, p)
        else:
            sx = np.asarray(state_scale, dtype=float).reshape(-1)
            if sx.size != n or not np.all(np.isfinite(sx)) or np.any(
                    sx <= 0):
                raise ValueError(f"'state_scale' must be {n} positive "
                                 f"numbers")
            self.Sx, self.Sxi = np.diag(sx), np.diag(1.0 / sx)
            self.Syi = _inverse_scale(output_scale, p)
            self.Sy = np.diag(1.0 / np.diag(self.Syi))
            size = np.linalg.norm(self.Syi @ F, axis=0)
            if np.any(size == 0) or not np.all(np.isfinite(size)):
                raise ValueError("'F' has a zero column")
            self.Sfi = np.diag(size)
            self.law_Syi = np.eye(p)    # the outputs are scaled already
        # F_s = S_y^-1 F S_f: unit columns in the scaled outputs.
        self.F = self.Syi @ F @ np.diag(1.0 / np.diag(self.Sfi))
        self.T = la.block_diag(self.Sx, np.diag(1.0 / np.diag(self.Sfi)))
        self.Ti = la.block_diag(self.Sxi, self.Sfi)

    def physical(self, g):
        """Gains of the scaled design in the model's units (in place)."""
        if not self.scaled:
            return g
        T, Ti, Syi = self.T, self.Ti, self.Syi
        per = lambda key, f: [f(m) for m in g[key]]      # noqa: E731
        g['M'] = per('M', lambda m: T @ m @ Ti)
        g['M_s'] = T @ g['M_s'] @ Ti
        g['R'] = per('R', lambda m: T @ m @ Syi)
        g['N'] = per('N', lambda m: T @ m @ Syi)
        g['N_s'] = T @ g['N_s'] @ Syi
        g['U'] = T @ g['U'] @ self.Sxi
        g['V'] = T @ g['V'] @ Syi
        g['C_au'] = self.Sy @ g['C_au'] @ Ti
        if 'Gamma2' in g:
            g['Gamma2'] = g['Gamma2'] @ Syi
        if 'GammaI' in g:
            g['GammaI'] = per('GammaI', lambda m: m @ Syi)
        sb = g.get('standby')
        if sb is not None:
            both = la.block_diag(Syi, self.Sfi)
            sb['M'] = [T @ m @ Ti for m in sb['M']]
            sb['N'] = [T @ m @ Syi for m in sb['N']]
            sb['R'] = [T @ m @ both for m in sb['R']]
            if 'Gamma2' in sb:
                sb['Gamma2'] = sb['Gamma2'] @ Syi
            if 'GammaI' in sb:
                sb['GammaI'] = [m @ Syi for m in sb['GammaI']]
                sb['GammaF'] = [m @ self.Sfi for m in sb['GammaF']]
        return g

    def projection(self, Tu, extra=0, default=None):
        """Observable-part projection in the model's units (`default`,
        the solved one, where the two coincide)."""
        if not self.scaled or Tu.shape[1] == 0:
            return default
        T = la.block_diag(self.T, np.eye(extra))
        Tu = la.orth(T @ Tu)
        return la.null_space(Tu.T).T


def _setup(model, D, F, decay, lipschitz, active, state_scale=None,
           output_scale=None):
    """Checked arguments and the augmented matrices both designs share,
    in the coordinates of the design (`_Scaling`)."""
    alpha = number(decay, 'decay')
    if alpha <= 0:
        raise ValueError(f"'decay' must be positive, got {decay!r}")
    acts = _activations(model, active)
    base = vertices(model, 0.0, lipschitz=lipschitz)
    C = _common_C(base)
    n = base.nstates
    D = _disturbance(D, n)
    F = _directions(F, C.shape[0])
    scl = _Scaling(n, C.shape[0], F, state_scale, output_scale)
    Cs = scl.Syi @ C @ scl.Sx if scl.scaled else C
    U, V, Cau = augmented_matrices(Cs, scl.F if scl.scaled else F)
    k = Cau.shape[1] - n
    structure = getattr(model, 'structure', None)
    A_s = structure.A_s if structure is not None else np.zeros((n, n))
    sim = (lambda a: scl.Sxi @ a @ scl.Sx)
    UA = [U @ np.hstack([sim(a), np.zeros((n, k))]) for a in base.A]
    UAs = U @ np.hstack([sim(A_s), np.zeros((n, k))])
    return alpha, acts, base, scl.Sxi @ D, U, V, Cau, UA, UAs, scl


def _reduction(pairs, coupling_tol, tol=1e-9,
               title="Theorem 3 (augmented observer)"):
    """Observable-part projection of augmented pairs (identity if none).

    Returns (T_o, T_u, modes): rows of T_o span the complement of the
    union of the pairs' unobservable subspaces (columns of T_u).  `title`
    names the design in the errors.
    """
    bases, modes = [], []
    for _, A, C in pairs:
        info = observability(A, C, tol)
        if info['unobservable'].size:
            bases.append(info['unobservable'])
            modes += list(info['modes'])
    N = pairs[0][1].shape[0]
    if not bases:
        return np.eye(N), np.zeros((N, 0)), []
    unstable = [m_ for m_ in modes if np.real(m_) > tol * max(1.0, abs(m_))]
    if unstable:
        # An unstable unobservable error grows from rounding alone.
        raise StructuralInfeasibilityError(
            title, f"{title}: unobservable modes "
            f"{np.round(unstable, 6).tolist()} are unstable; no observer, "
            f"full or reduced, can estimate this fault set")
    Tu = la.orth(np.hstack(bases), rcond=1e-8)
    To = la.null_space(Tu.T).T
    for label, A, _ in pairs:
        coupling = np.linalg.norm(To @ A @ Tu) / max(np.linalg.norm(A),
                                                     1e-300)
        if coupling > coupling_tol:
            raise StructuralInfeasibilityError(
                title, f"{title}: rule {label} has "
                f"unobservable modes {np.round(modes, 6).tolist()} whose "
                f"subspace is not common to the rules (coupling "
                f"{coupling:.1e}); the observer cannot be reduced", label,
                coupling)
    return To, Tu, modes


def _tagged(checks, tag):
    for chk in checks:
        chk.condition = f"{tag}: {chk.condition}"
    return checks


def _zero_fault_rows(n, N):
    """``P_f = [0 I]``: the pseudo-measurement ``fbar = 0`` of standby."""
    return np.hstack([np.zeros((N - n, n)), np.eye(N - n)])
