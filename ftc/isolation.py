"""The bank of isolation observers (eqs. 47-51) and its structure decision.

Every isolable observer of a `design.IsolationBank` runs in the same
block: its state ``z_m = Pi_m x`` (the full state, or the observable part
for a reduced observer) is stored padded to n entries, and one numpy call
updates all of them per step, so the paper's ten observers cost one Python
call, not ten.  For observer m (eq. 48)::

    dz_m = Pi_m f_TS(t, R_m z_m, u) + sum_i h_i H_m,i (yhat_m - y_f)[kept_m]

with ``xhat_m = R_m z_m``.  Observer m ignores the sensors S_m, so a fault
on those sensors never reaches it: it stays quiet exactly when every
faulty sensor is in S_m (a fault signature, the bank's structure matrix).

**Residuals and thresholds.**  Each observer's residual on its kept
sensors is evaluated (`ftc.Evaluation`) channel by channel and compared
with a threshold per channel (``design.residual_bound``: the channel's
own fault-free bound, in its own units), or, in the paper's form, as one
norm against one number.  ``<prefix>_r[m]`` is the largest ratio of
evaluated residual to threshold (unit-free: the observer fires above 1).

**The mean test.**  The moving RMS sees a fault against the noise's RMS,
so a small steady offset under the noise, such as the residual left by a
slow ramp that an observer's gains mostly absorb, never crosses it.  With
``mean_thresholds``, each channel is also tested on the magnitude of its
signed first-order low-pass (``tau df/dt = r - f``), against its own
threshold (``design.residual_bound`` with ``evaluation='mean'``): the
noise averages out of f over tau, an offset does not.  A channel is over
when either test is (departure D46).

**Thresholds that follow the run flown.**  With ``adaptive`` (an
`AdaptiveThreshold`), each channel's threshold is its constant one plus
the margin times a bound of the residual that the model error causes
(`design.error_envelope`): the block runs the envelope's filters
``dz = -lambda z + W(t)`` on a size ``W_m(t)`` of the model error that a
callable gives from the measurements and inputs at each instant, so a
plant that leaves the T-S model along the run (the winged cone steered by
a faulty sensor) raises the thresholds of the observers it affects while
it does, and not for good (departure D40).

**Decision (structure matrix).**  The paper's eq. (56) picks the one
observer whose reduced residual stays small while its full residual is
large; with observers that each ignore two of five sensors a single fault
leaves four observers quiet, and eq. (56) then has no unique answer.  The
block reasons on the structure matrix instead (`structure_decision`).
Observer m *fires* once it has exceeded its threshold for `hold` seconds
in total since the decision was enabled (``<prefix>_fired[m]``,
latched).  A threshold from a fault-free bound makes firing reliable
evidence; staying quiet is evidence only as far as the observer would
surely have fired (`design.fault_sensitivity`: an observer whose gains
track a sensor absorbs its bias, or a slow ramp).  So, from `hold`
seconds after the enable input rose (the detector's alarm):

* the candidate sets are those of at most the bank's number of faults
  that every fired observer can see (each fired observer keeps at least
  one sensor of the set);
* a quiet observer that would surely have fired on a sensor (score at
  least 1) rules out the candidates containing it, unless it rules out
  all of them; the smallest candidates left win, ranked by the quiet
  observers' capped scores, and the best must beat the next by
  `decision_margin`, otherwise only their common sensors are named
  (``ambiguous``);
* for `settle` seconds after an observer fires, the quiet ones do not
  count yet (the others may be about to fire on the same fault): only
  the sensors every smallest explanation shares are named
  (``confirming``);
* a decision refines the last set decided (``refine``): while some set
  that contains it explains the firing and no quiet observer surely
  rules that set out, only such sets are candidates (the sensors an
  ``ambiguous`` or ``confirming`` decision names count as decided: every
  explanation left has them).  Faults persist, so
  a sensor once decided stays named, and {V} grows to {V, h} instead of
  giving way to a smaller set that a slow fault's absorbed residuals
  happen to leave consistent.  The block needs no memory for this: its
  clocks (when each observer fired, when the bank became ready) hold the
  firing history, and the decision replays it.

A V fault makes the observers that keep V fire; {V} is then the one
smallest set they all see.  An h fault joining later makes the observers
that ignore V but keep h fire as well, and the decision refines to
{V, h}: a sensor is named only once observers that keep it have fired.

``<prefix>_set`` is the decided set's code (`ftc.set_mask`, 0 while
nothing is decided) and ``<prefix>_status`` one of `STATUS`.

**What the designed bank can isolate.**  `signature_decision` replays the
same decision on the firing the signature promises for given faults,
sizes and onsets, without simulating a residual, and `bank_isolability`
does so for every candidate set: a set whose only witnesses against a
rival are observers that absorb its faults is reported, with the rival
and the gap (departure D45).
"""

import functools
import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import control as ct
import numpy as np

import design as _design

from . import _kernel
from .detection import _check_model, _measurements, _premise_source
from .estimation import mask_set
from .protocol import attach, block_info
from .residuals import Evaluation, residual_memo

__all__ = ['create_isolation_iosystem', 'STATUS', 'structure_decision',
           'bank_isolability', 'signature_decision',
           'AdaptiveThreshold', 'bank_channels']


@dataclass(frozen=True)
class AdaptiveThreshold:
    """The model-error part of the bank's thresholds, evaluated online.

    Observer m's threshold on channel j is ``J_mj + margin * B_mj(t)``, with
    B the bound of `design.ErrorEnvelope` evaluated as the residual is,
    driven by ``size(t, y, u)[m]``.

    Attributes
    ----------
    envelopes : mapping
        Faulty set -> `design.ErrorEnvelope` of the observer ignoring it.
    size : callable
        ``size(t, y, u)`` -> array (M, n): a bound on the size of each
        state's model error for each observer, in the order of the block's
        ``faulty_sets``, from the measurements y (model outputs) and the
        control inputs u.
    margin : float
        Safety factor on the bound (>= 1).
    scales : mapping, optional
        Faulty set -> a positive size per kept channel that the block
        divides the bound by before evaluating it (the evaluation's state
        holds its square): the bound's typical size, so that the state
        stays of order one however large the model error grows (default:
        the constant thresholds).

    Examples
    --------
    A constant model error of 0.1 on every state of the 4-sensor example:
    each observer's filters are the block's last states, and its
    thresholds grow from the constant 0.5 as they fill.

    >>> model = ftc.examples.four_sensor_model()
    >>> bank = design.isolation_bank(model, faults=2, decay=0.3, active=0.0)
    >>> obs = [o for o in bank if o.isolable]
    >>> envelopes = {o.faulty: design.error_envelope(o.result, model,
    ...                                              active=[0.0])
    ...              for o in obs}
    >>> size = lambda t, y, u: np.full((len(obs), 4), 0.1)
    >>> iso = ftc.create_isolation_iosystem(
    ...     model, bank, {o.faulty: [0.5, 0.5] for o in obs},
    ...     adaptive=ftc.AdaptiveThreshold(envelopes, size, margin=1.25))
    >>> iso.state_labels[-1].startswith('iso_adapt')
    True
    """
    envelopes: Mapping
    size: Callable
    margin: float = 1.0
    scales: Mapping | None = None


def _adaptive(adaptive, observers, n, p, per_channel, J):
    """The envelopes as padded arrays: rates (M, L), gain (M, p, n, L),
    and the scale of the bound (M, p; by default the thresholds J)."""
    if adaptive is None:
        return None
    if not isinstance(adaptive, AdaptiveThreshold):
        raise TypeError("'adaptive' must be an ftc.AdaptiveThreshold")
    if not per_channel:
        raise ValueError("'adaptive' needs thresholds per channel "
                         "(design.ResidualBound), not the paper's epsilon")
    if not (np.isfinite(adaptive.margin) and adaptive.margin >= 1.0):
        raise ValueError(f"'adaptive' margin must be >= 1, got "
                         f"{adaptive.margin}")
    if not callable(adaptive.size):
        raise TypeError("'adaptive' size must be callable (t, y, u)")
    keyed = {tuple(sorted(int(k) for k in key)): env
             for key, env in adaptive.envelopes.items()}
    envs = []
    for obs in observers:
        env = keyed.get(obs.faulty)
        if not isinstance(env, _design.ErrorEnvelope):
            raise ValueError(f"'adaptive' has no envelope for the observer "
                             f"{obs.name} (faulty set {obs.faulty})")
        if tuple(env.outputs) != tuple(obs.kept) or env.gain.shape[1] != n:
            raise ValueError(f"'adaptive' envelope of {obs.name} covers the "
                             f"outputs {env.outputs} and "
                             f"{env.gain.shape[1]} states; the observer "
                             f"keeps {obs.kept} of a {n}-state model")
        envs.append(env)
    L = max(e.rates.size for e in envs)
    rates = np.ones((len(envs), L))
    gain = np.zeros((len(envs), p, n, L))
    for m, (obs, env) in enumerate(zip(observers, envs)):
        k = env.rates.size
        rates[m, :k] = env.rates
        gain[m, list(obs.kept), :, :k] = env.gain
    scale = np.where(np.isfinite(J), J, 1.0)
    if adaptive.scales is not None:
        keyed = {tuple(sorted(int(k) for k in key)): val
                 for key, val in adaptive.scales.items()}
        scale = np.ones((len(envs), p))
        for m, obs in enumerate(observers):
            val = np.asarray(keyed.get(obs.faulty, []),
                             dtype=float).reshape(-1)
            if val.size != len(obs.kept) or not np.all(np.isfinite(val)) \
                    or np.any(val <= 0):
                raise ValueError(f"'adaptive' scales must give "
                                 f"{len(obs.kept)} positive numbers for the "
                                 f"observer {obs.name}")
            scale[m, list(obs.kept)] = val
    return rates, gain, adaptive.size, float(adaptive.margin), scale

#: Values of ``<prefix>_status``.
STATUS = {0: 'waiting', 1: 'decided',
          2: "more faulty sensors than the bank's hypothesis",
          3: 'ambiguous', 4: 'confirming'}


@functools.lru_cache(maxsize=32)
def _candidates(kept, shape, nfaults, expect, times):
    kept = np.frombuffer(kept, dtype=bool).reshape(shape)
    expect = np.frombuffer(expect, dtype=float).reshape(shape)
    times = np.frombuffer(times, dtype=float).reshape(shape)
    p = shape[1]
    sets = [c for m in range(1, nfaults + 1)
            for c in itertools.combinations(range(p), m)]
    member = np.zeros((len(sets), p), dtype=bool)
    for c, s in enumerate(sets):
        member[c, list(s)] = True
    sees = (member.astype(int) @ kept.T.astype(int)) > 0        # C, M
    weight = np.max(member[:, None, :] * expect[None], axis=2)   # C, M
    # How long observer m takes to fire on set c: on the sensor that gives
    # its weight (the slowest of those that do).
    best = member[:, None, :] & (expect[None] >= weight[:, :, None] - 1e-12)
    top = np.argmax(np.where(best, times[None] + 1.0, 0.0),
                    axis=2).astype(np.int64)                     # C, M
    wait = times[np.arange(shape[0])[None, :], top]               # C, M
    out = (member.sum(axis=1).astype(np.int64),
           (member @ (1 << np.arange(p))).astype(np.int64), sees, weight,
           wait, top)
    for a in out:
        a.setflags(write=False)
    return out


def candidate_sets(kept, nfaults, expected=None, times=None):
    """The candidate faulty sets of a bank, as the decision reads them.

    Parameters
    ----------
    kept : array_like of bool, shape (M, p)
    nfaults : int
    expected : array_like, shape (M, p), optional
        As in `structure_decision` (`kept` by default).
    times : array_like, shape (M, p), optional
        Response time of observer m to a fault of sensor j (s,
        `design.fault_sensitivity` with ``times=True``); 0 (not known)
        by default.

    Returns
    -------
    size, code : ndarray of int, shape (C,)
        Every set of 1 to `nfaults` sensors: its size and `set_mask` code.
    sees : ndarray of bool, shape (C, M)
        Whether observer m keeps a sensor of set c.
    weight : ndarray, shape (C, M)
        How surely observer m fires on set c: its largest expectation
        over the set's sensors, capped at 1.
    wait : ndarray, shape (C, M)
        Response time of observer m to set c: that of the sensor of c
        that gives its weight.
    top : ndarray of int, shape (C, M)
        That sensor (the slowest, among equal weights).

    Examples
    --------
    Three sensors, observers ignoring one each, at most one fault:

    >>> from ftc.isolation import candidate_sets
    >>> size, code, sees, weight, wait, top = candidate_sets(
    ...     ~np.eye(3, dtype=bool), 1, times=[[0, 1, 2], [3, 0, 1], [2, 4, 0]])
    >>> size.tolist(), code.tolist(), sees.astype(int).tolist()
    ([1, 1, 1], [1, 2, 4], [[0, 1, 1], [1, 0, 1], [1, 1, 0]])
    >>> wait.tolist()
    [[0.0, 3.0, 2.0], [1.0, 0.0, 4.0], [2.0, 1.0, 0.0]]
    """
    kept = np.ascontiguousarray(kept, dtype=bool)
    expect = kept.astype(float) if expected is None else np.clip(
        np.asarray(expected, dtype=float), 0.0, 1.0) * kept
    wait = np.zeros(kept.shape) if times is None else np.broadcast_to(
        np.asarray(times, dtype=float), kept.shape) * kept
    if not np.all(np.isfinite(wait)) or np.any(wait < 0):
        raise ValueError("'times' must be finite and nonnegative")
    return _candidates(kept.tobytes(), kept.shape, int(nfaults),
                       np.ascontiguousarray(expect).tobytes(),
                       np.ascontiguousarray(wait, dtype=float).tobytes())


def structure_decision(fired, kept, ready, nfaults, expected=None,
                       settled=None, margin=0.25, decided=None, times=None,
                       ages=None):
    """The decided set from the firing pattern, over a time axis.

    Parameters
    ----------
    fired : array_like of bool, shape (M, T)
        Whether observer m has fired by time k.
    kept : array_like of bool, shape (M, p)
        ``kept[m, j]``: observer m uses sensor j.
    ready : array_like of bool, shape (T,)
        Whether a decision may be taken (the alarm has lasted `hold`).
    nfaults : int
        The bank's hypothesis: at most this many faulty sensors.
    expected : array_like, shape (M, p), optional
        How surely observer m fires on a fault of sensor j, in [0, 1]
        (`design.fault_sensitivity`, capped at 1); `kept` by default.  A
        quiet observer contradicts a candidate set by its largest
        expectation over the set's sensors.
    settled : array_like of bool, shape (M, T), optional
        Whether observer m has been fired long enough for the others to
        have reacted to the same fault (the block's `settle`); `fired` by
        default.  While a fired observer has not settled, the quiet ones
        are not yet evidence: only the sensors that every smallest
        explanation of the firing shares are named (status
        ``confirming``).
    margin : float, optional
        How much less contradicted (in observers' worth of evidence) the
        chosen candidate must be than any other of its size; closer ones
        are ambiguous, and only their common sensors are named.
    decided : array_like of int, shape (T,), optional
        The set last decided before time k (its code, 0 for none; the
        sensors an ``ambiguous`` or ``confirming`` decision named count as
        decided, since every candidate left had them): a decision is a
        refinement of it.  While some set that contains it
        explains the firing and no quiet observer surely rules that set
        out, only such sets are candidates, so a sensor once decided
        stays named (faults persist) and the decision grows from {V} to
        {V, h}; otherwise it is reconsidered from the firing alone.  The
        block replays its firing history to know it
        (``ftc._kernel.refined_decision``).
    times : array_like, shape (M, p), optional
        Response time of observer m to a fault of sensor j (s); with
        `ages`, a quiet observer that surely fires on a candidate set (on
        its sensor j) rules it out only once it has had that time since
        the set's fault on j began: since the first firing that the set
        explains only by j (an observer that keeps j and none of its
        other sensors), or the latest firing if there is none.  Until
        then the candidate is not admitted: it is not named alone, only
        the sensors that every explanation of the firing shares are
        (status ``confirming``), so a set whose slow observers are yet to
        react is not named in place of another (the field's decision
        latency).  A fired observer that surely fires on sensor j dates
        j's fault: it began at most its response time before that
        firing, so an observer that fired earlier is explained by
        another sensor of the set or not at all.  A time of 0 is not
        known: the silence counts at once, and the firing dates nothing.
    ages : array_like, shape (M, T), optional
        Time since observer m fired, at each time (s; read where it has
        fired); every candidate is admitted by default.

    Returns
    -------
    mask : ndarray of int, shape (T,)
        Code of the decided set (`set_mask`), 0 when none.
    status : ndarray of int, shape (T,)
        Keys of `STATUS`.

    Examples
    --------
    Three sensors, observers ignoring {0}, {1} and {2}, one fault: the two
    observers that keep sensor 0 fired, so sensor 0 is faulty; all three
    fired, which no single faulty sensor explains.

    >>> kept = ~np.eye(3, dtype=bool)
    >>> fired = np.array([[0, 1], [1, 1], [1, 1]], dtype=bool)
    >>> mask, status = ftc.structure_decision(fired, kept, [True, True], 1)
    >>> mask.tolist(), status.tolist()
    ([1, 0], [1, 2])

    The first pattern while the second observer has only just fired: the
    two fired observers share only sensor 0, which is named, to be
    confirmed; with only the third fired, sensors 0 and 1 both explain
    it and nothing is named until the quiet observers count.

    >>> settled = np.array([[0], [0], [1]], dtype=bool)
    >>> mask, status = ftc.structure_decision(fired[:, :1], kept, [True],
    ...                                       1, settled=settled)
    >>> mask.tolist(), [ftc.STATUS[s] for s in status]
    ([1], ['confirming'])
    >>> mask, status = ftc.structure_decision(
    ...     np.array([[0], [0], [1]], dtype=bool), kept, [True], 1,
    ...     settled=np.zeros((3, 1), dtype=bool))
    >>> mask.tolist(), [ftc.STATUS[s] for s in status]
    ([0], ['confirming'])
    """
    fired = np.asarray(fired, dtype=bool)
    kept = np.asarray(kept, dtype=bool)
    ready = np.asarray(ready, dtype=bool).reshape(-1)
    settled = fired if settled is None else \
        np.asarray(settled, dtype=bool) & fired
    last = np.zeros(ready.shape, dtype=np.int64) if decided is None else \
        np.broadcast_to(np.asarray(decided, dtype=np.int64).reshape(-1),
                        ready.shape)
    ages = np.full(fired.shape, np.inf) if ages is None else \
        np.broadcast_to(np.asarray(ages, dtype=float), fired.shape)
    cand = candidate_sets(kept, nfaults, expected, times)
    steps = np.unique(cand[4])
    full = (1 << kept.shape[1]) - 1
    # Per sensor, the observers sure to fire on it and their response
    # times (those of the single-sensor candidates; 0 bounds nothing).
    single = cand[0] == 1
    sensor = np.log2(cand[1][single]).round().astype(int)
    sure = np.zeros(kept.shape, dtype=bool)
    wait = np.zeros(kept.shape)
    sure[:, sensor] = ((cand[3][single] >= _kernel.SURE)
                       & (cand[4][single] > 0)).T
    wait[:, sensor] = cand[4][single].T
    mask = np.zeros(ready.shape, dtype=int)
    status = np.zeros(ready.shape, dtype=int)
    memo = {}
    for k in range(ready.size):
        # The patterns change a few times per run: each is decided once
        # per set of response times the fired observers have passed and
        # per order of events (which firings are older than the newest
        # fault on each sensor that a later sure firing allows).
        f, s = fired[:, k], settled[:, k]
        a = np.where(f, ages[:, k], 0.0)
        passed = np.searchsorted(steps, a, side='right')
        newest = np.min(np.where(sure & f[:, None], a[:, None] + wait,
                                 np.inf), axis=0)
        order = f[:, None] & (a[:, None] <= newest[None, :] + 1e-9)
        key = (f.tobytes(), s.tobytes(), bool(ready[k]), int(last[k]),
               passed.tobytes(), order.tobytes())
        if key not in memo:
            memo[key] = _kernel.bank_decision(
                np.ascontiguousarray(f), np.ascontiguousarray(s),
                bool(ready[k]), int(last[k]), np.ascontiguousarray(a),
                *cand, kept, full, float(margin))
        mask[k], status[k] = memo[key]
    return mask, status



def _signature(kept, expected, times):
    """Checked (kept, scores, response times) of a bank's signature."""
    kept = np.asarray(kept, dtype=bool)
    if kept.ndim != 2:
        raise ValueError(f"'kept' must be an (M, p) array, got shape "
                         f"{kept.shape}")
    M, p = kept.shape
    score = kept.astype(float) if expected is None else np.asarray(
        expected, dtype=float)
    if score.shape != (M, p) or not np.all(np.isfinite(score)) or \
            np.any(score < 0):
        raise ValueError(f"'expected' must be {M} x {p} nonnegative finite "
                         f"scores, got shape {score.shape}")
    wait = np.zeros((M, p)) if times is None else np.asarray(times,
                                                             dtype=float)
    if wait.shape != (M, p) or not np.all(np.isfinite(wait)) or \
            np.any(wait < 0):
        raise ValueError(f"'times' must be {M} x {p} nonnegative finite "
                         f"response times, got shape {wait.shape}")
    return kept, score * kept, wait * kept


def signature_decision(kept, nfaults, faults, expected=None, times=None,
                       hold=1.0, settle=None, margin=0.25, refine=True):
    """The decision a bank's signature predicts for a sequence of faults.

    No residual is simulated: observer m is taken to fire on the faults
    exactly as its signature says (`design.MethodDesign.fault_signatures`),
    at the first onset of a sensor j it surely fires on (``expected[m, j]``
    times the fault's size at least 1) plus its response time
    ``times[m, j]`` (`hold` where that is not known), and never otherwise.
    The block's decision (`structure_decision`, with its order of events
    and its refinement) is then replayed on those clocks, the alarm taken
    at the first onset.  Where the simulated decision differs from this
    one, an observer did not behave as its design says; where this one is
    wrong, the bank cannot isolate these faults even then.

    Parameters
    ----------
    kept : array_like of bool, shape (M, p)
        ``kept[m, j]``: observer m uses sensor j.
    nfaults : int
        The bank's hypothesis: at most this many faulty sensors.
    faults : mapping
        Faulty sensor index -> ``(onset, size)``: onset in s, size in
        multiples of the smallest fault of interest the signature is for.
    expected : array_like, shape (M, p), optional
        How surely observer m fires on that smallest fault of sensor j
        (not capped here); `kept` by default (the bare structure).
    times : array_like, shape (M, p), optional
        Response time of observer m to it (s; 0: not known).
    hold, settle, margin : float, optional
        The block's `hold`, `settle` (`hold` by default) and
        `decision_margin`.
    refine : bool, optional
        The block's `refine`.

    Returns
    -------
    sensors : tuple of int
        The final decided set (empty when nothing is named).
    status : str
        Its `STATUS` text.
    timeline : list of (float, tuple)
        Each time the named set changes, and the set.

    Raises
    ------
    ValueError
        For shapes that do not match `kept`, a sensor outside it, or
        scores, times, onsets or sizes that are negative or not finite.

    Examples
    --------
    Four sensors and one observer per ignored pair, at most two faults.
    Sensor 0 fails at 10 s and sensor 2 at 20 s: first {0}, then the
    refinement {0, 2} once the observers ignoring 0 fire on sensor 2.

    >>> pairs = list(itertools.combinations(range(4), 2))
    >>> kept = np.array([[j not in pair for j in range(4)] for pair in pairs])
    >>> ftc.signature_decision(kept, 2, {0: (10.0, 1.0), 2: (20.0, 1.0)},
    ...                        times=np.ones(kept.shape))
    ((0, 2), 'decided', [(11.0, (0,)), (21.0, (0, 2))])
    """
    kept, score, wait = _signature(kept, expected, times)
    M, p = kept.shape
    hold = float(hold)
    settle = hold if settle is None else float(settle)
    if not (np.isfinite(hold) and hold > 0 and np.isfinite(settle)
            and settle >= 0):
        raise ValueError(f"'hold' must be positive and 'settle' "
                         f"nonnegative, got {hold!r} and {settle!r}")
    fire = np.full(M, np.inf)
    onsets = []
    for j, spec in dict(faults).items():
        try:
            onset, size = (float(v) for v in spec)
        except (TypeError, ValueError):
            onset = size = np.nan
        if not (isinstance(j, (int, np.integer)) and 0 <= j < p):
            raise ValueError(f"'faults' names the sensor {j!r}; the bank "
                             f"has sensors 0 to {p - 1}")
        if not (np.isfinite(onset) and onset >= 0 and np.isfinite(size)
                and size >= 0):
            raise ValueError(f"'faults'[{j}] must be a nonnegative finite "
                             f"(onset, size), got {spec!r}")
        sure = score[:, j] * size >= _kernel.SURE
        when = onset + np.where(wait[:, j] > 0, wait[:, j], hold)
        fire = np.where(sure, np.minimum(fire, when), fire)
        onsets.append(onset)
    if not onsets:
        return (), STATUS[0], []
    first = min(onsets)
    cand = candidate_sets(kept, nfaults, score, wait)
    delays = _kernel.response_delays(cand[3], cand[4])
    full = (1 << p) - 1
    fired_at = fire[np.isfinite(fire)]
    # The decision changes only at a firing, a settling, a response time
    # after a firing, or when the bank becomes ready.
    instants = sorted({first + hold, *fired_at, *(fired_at + settle),
                       *(f + d for f in fired_at for d in delays)})
    timeline, named, status = [], (), STATUS[0]
    for t in instants:
        evidence = np.where(fire <= t + 1e-12, hold, 0.0)
        age = np.where(fire <= t + 1e-12, t - fire, 0.0)
        code, st = _kernel.refined_decision(
            evidence, np.ascontiguousarray(age), t - first, hold, settle,
            bool(refine), *cand, delays, kept, full, float(margin))
        sensors = mask_set(int(code))
        if sensors != named:
            timeline.append((float(t), sensors))
        named, status = sensors, STATUS[int(st)]
    return named, status, timeline


def bank_isolability(kept, nfaults, expected=None, times=None, sizes=None,
                     hold=1.0, settle=None, margin=0.25):
    """Which faulty sets a bank's decision tells apart, from its signature.

    The structure matrix says which observers *can* see a set; the fault
    signature (`design.MethodDesign.fault_signatures`) says how surely each
    one fires on faults of a given size, through its own thresholds.  For
    each candidate set, with every fault starting at once, this replays
    the block's decision on the firing the signature predicts
    (`signature_decision`): observers that might fire (a score under 1)
    are taken as quiet, and a quiet one weighs against each other
    candidate by its score for the smallest faults, as in the block.  So
    a set whose only witnesses against a rival are weak observers is
    reported as such, and the number says by how much it misses.  Faults
    that start one after the other can fare better (the decision
    refines the set named first) or worse; `signature_decision` tells.

    Parameters
    ----------
    kept : array_like of bool, shape (M, p)
        ``kept[m, j]``: observer m uses sensor j.
    nfaults : int
        The bank's hypothesis: at most this many faulty sensors.
    expected : array_like, shape (M, p), optional
        How surely observer m fires on the smallest fault of interest of
        sensor j (not capped here); `kept` by default (the bare structure).
    times : array_like, shape (M, p), optional
        Response time of observer m to it (s; 0: not known).
    sizes : array_like, shape (p,), optional
        The faults' sizes in multiples of those smallest faults (1 by
        default).
    hold, settle, margin : float, optional
        The block's `hold`, `settle` and `decision_margin`.

    Returns
    -------
    dict
        Set (sorted tuple of sensor indices) -> dict with ``isolable``
        (the decision names exactly the set), ``decided`` (the set it
        names), ``status`` (`STATUS` text), ``gap`` (how much more the
        quiet observers contradict the nearest rival of at most the set's
        size that also explains the firing, in observers' worth; inf when
        a quiet observer rules every such rival out, -inf when a smaller
        one explains it; a decision needs `margin`) and ``rival`` (that
        rival, None when there is none).

    Raises
    ------
    ValueError
        As `signature_decision`, and for sizes that are negative or not
        finite.

    Examples
    --------
    Three sensors, one observer per ignored sensor, one fault.  With the
    bare structure every single fault is told apart.

    >>> kept = ~np.eye(3, dtype=bool)
    >>> iso = ftc.bank_isolability(kept, 1)
    >>> [iso[(j,)]['isolable'] for j in range(3)]
    [True, True, True]

    If the observer ignoring sensor 0 barely sees sensor 1, and the one
    ignoring sensor 1 barely sees sensor 0 (each absorbs those faults), a
    fault on sensor 1 fires only the third observer, which keeps 0 and 1,
    and the two weak silences cannot tell 1 from 0: the bank names
    nothing, unless the fault is large enough for the first to fire.

    >>> weak = kept.astype(float); weak[0, 1], weak[1, 0] = 0.2, 0.1
    >>> iso = ftc.bank_isolability(kept, 1, weak)[(1,)]
    >>> iso['isolable'], iso['status'], iso['rival'], round(iso['gap'], 2)
    (False, 'ambiguous', (0,), -0.1)
    >>> ftc.bank_isolability(kept, 1, weak, sizes=[1, 5, 1])[(1,)]['isolable']
    True
    """
    kept, score, wait = _signature(kept, expected, times)
    M, p = kept.shape
    size = np.ones(p) if sizes is None else np.asarray(sizes, dtype=float)
    if size.shape != (p,) or not np.all(np.isfinite(size)) or \
            np.any(size < 0):
        raise ValueError(f"'sizes' must be {p} nonnegative finite numbers, "
                         f"got {sizes!r}")
    n_, codes, sees, weight = candidate_sets(kept, nfaults, score, wait)[:4]
    sets = [mask_set(int(c)) for c in codes]
    out = {}
    for c, truth in enumerate(sets):
        decided, status, _ = signature_decision(
            kept, nfaults, {j: (0.0, size[j]) for j in truth}, score, wait,
            hold=hold, settle=settle, margin=margin)
        # Rivals: the other sets of at most this size that every fired
        # observer can see, and that no quiet observer surely rules out.
        fired = np.any(score[:, list(truth)] * size[list(truth)]
                       >= _kernel.SURE, axis=1)
        quiet = ~fired
        against = weight[:, quiet].sum(axis=1)
        explains = np.all(sees[:, fired], axis=1)
        ruled = np.any(weight[:, quiet] >= _kernel.SURE, axis=1)
        gap, rival = np.inf, None
        for d in np.flatnonzero(explains & ~ruled):
            if d == c or n_[d] > n_[c]:
                continue
            g = -np.inf if n_[d] < n_[c] else against[d] - against[c]
            if g < gap:
                gap, rival = float(g), sets[d]
        out[truth] = dict(isolable=decided == truth, decided=decided,
                          status=status, gap=gap, rival=rival)
    return out


def _per_observer(table, label, observers, p):
    """A mapping faulty set -> p nonnegative numbers as an (M, p) array
    in the observers' order (None stays None)."""
    if table is None:
        return None
    keyed = {tuple(sorted(int(k) for k in key)): np.asarray(
        val, dtype=float).reshape(-1) for key, val in table.items()}
    out = np.zeros((len(observers), p))
    for m, obs in enumerate(observers):
        val = keyed.get(obs.faulty)
        if val is None or val.size != p or not np.all(np.isfinite(val)) \
                or np.any(val < 0):
            raise ValueError(f"'{label}' must give {p} nonnegative "
                             f"numbers for the observer {obs.name}")
        out[m] = val
    return out


def _thresholds(observers, thresholds, p, label='thresholds'):
    """Per observer, its thresholds as an (M, Q) array; Q = p (per
    channel) or 1 (the paper's norm)."""
    if isinstance(thresholds, (int, float)) and not isinstance(
            thresholds, bool):
        eps = float(thresholds)
        if not (np.isfinite(eps) and eps > 0):
            raise ValueError(f"'{label}' must be positive, got "
                             f"{thresholds!r}")
        return np.full((len(observers), 1), eps), False
    if not isinstance(thresholds, Mapping):
        raise TypeError(f"'{label}' must be a number (the paper's "
                        "epsilon on each reduced residual norm) or a "
                        "mapping from faulty sets to per-sensor thresholds "
                        "(design.residual_bound results or arrays over the "
                        "kept sensors)")
    keyed = {tuple(sorted(int(k) for k in key)): val
             for key, val in thresholds.items()}
    J = np.full((len(observers), p), np.inf)
    for m, obs in enumerate(observers):
        if obs.faulty not in keyed:
            raise ValueError(f"'{label}' has no entry for the observer "
                             f"{obs.name} (faulty set {obs.faulty})")
        val = keyed[obs.faulty]
        if isinstance(val, _design.ResidualBound):
            kind = val.evaluation
            if kind is not None and (kind == 'mean') != (
                    label == 'mean_thresholds'):
                raise ValueError(
                    f"'{label}'[{obs.faulty}] bounds the {kind!r} "
                    f"evaluation; " + ("the mean test needs "
                                       "residual_bound(..., "
                                       "evaluation='mean')"
                                       if label == 'mean_thresholds' else
                                       "the mean test's bounds go in "
                                       "'mean_thresholds'"))
            if tuple(val.outputs) != tuple(obs.kept):
                raise ValueError(f"'{label}'[{obs.faulty}] bounds the "
                                 f"outputs {val.outputs}, observer "
                                 f"{obs.name} keeps {obs.kept}")
            val = val.threshold
        val = np.asarray(val, dtype=float).reshape(-1)
        if val.size != len(obs.kept) or not np.all(np.isfinite(val)) or \
                np.any(val <= 0):
            raise ValueError(f"'{label}'[{obs.faulty}] must be "
                             f"{len(obs.kept)} positive numbers (one per "
                             f"kept sensor of {obs.name})")
        J[m, list(obs.kept)] = val
    return J, True


def create_isolation_iosystem(model, bank, thresholds, evaluation='rms',
                              tau=1.0, hold=1.0, settle=None,
                              decision_margin=0.25, refine=True,
                              measurements=None, premise='estimate',
                              enable=None, signatures=None,
                              response_times=None, adaptive=None,
                              mean_thresholds=None, prefix='iso',
                              name='isolation'):
    """Isolation bank block: residuals, thresholds and the set decision.

    Parameters
    ----------
    model : IT2TSSystem
    bank : design.IsolationBank
        Only its isolable observers are run.
    thresholds : float or mapping
        Per observer, keyed by its faulty set: a `design.ResidualBound`
        or an array of thresholds over its kept sensors (in their units);
        or one number, the paper's epsilon of ``J^r`` (eq. 54 with
        ``r(0) = 0``) for every reduced residual norm.
    evaluation, tau, measurements
        As in `create_detection_iosystem`.
    hold : float, optional
        Seconds above its threshold an observer needs to count as fired,
        and seconds after the enable input rises before the first
        decision (the residuals' time to react).
    settle : float, optional
        Seconds an observer must have been fired before the quiet ones
        count against a candidate (`hold` by default): the observers that
        keep the same faulty sensor react at different speeds, and one
        that is about to fire is not yet evidence.  Until then only the
        sensors common to every smallest explanation are named.
    decision_margin : float, optional
        `structure_decision`'s ``margin``.
    refine : bool, optional
        Each decision refines the last set decided (`structure_decision`'s
        ``decided``), so a sensor once decided stays named while a set
        containing it explains the firing (default); False decides every
        instant from its firing pattern alone.
    premise : {'estimate', 'measurement'}, optional
        Grades from each observer's estimate, or from the measurements
        (C = I); with measurements, each observer reads its kept sensors
        and its own estimate of the sensors it ignores, so a faulty
        premise sensor does not skew the observers that ignore it.
    enable : str, optional
        Name of an extra input (the detector's ``det_latch``): evidence
        accumulates only while it is above 0.5, so the bank decides after
        a detected fault, not on a model-error transient before any
        alarm.  Without it the bank is always enabled.
    signatures : mapping, optional
        Faulty set -> per-sensor fault sensitivity of that observer
        (`design.MethodDesign.fault_signatures`): how surely it fires on
        the smallest fault of each sensor.  It weighs the quiet observers'
        contradictions in the decision; without it every kept sensor
        counts fully.
    response_times : mapping, optional
        Faulty set -> per-sensor response time of that observer (s,
        `design.MethodDesign.fault_signatures` with ``times=True``): a
        candidate set is admitted only once the observers that surely
        fire on its sensors have had their time since the latest firing
        (`structure_decision`'s `times`).  Without it every candidate is
        admitted at once.
    adaptive : AdaptiveThreshold, optional
        Adds to each threshold the online bound of the residual that the
        model error causes (the module's "Thresholds that follow the run
        flown"); the block then has the envelopes' filter states
        ``<prefix>_adapt[k]`` after its others.  Needs thresholds per
        channel; the sampled execution does not run it.
    mean_thresholds : mapping, optional
        Per observer, as `thresholds` (per channel): the thresholds of the
        mean test (the module's "The mean test"), run beside the
        `evaluation`.  Each observer's filters are then its evaluation's,
        followed by one mean filter per sensor, and ``thresholds`` has
        the mean test's columns after the others.  Not with `adaptive`,
        nor with the ``'raw'`` evaluation.
    prefix : str, optional
        Outputs ``<prefix>_r[m]`` (largest evaluated residual over
        threshold of observer m), ``<prefix>_fired[m]``, ``<prefix>_set``
        and ``<prefix>_status``.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        States: ``<prefix>_z<m>[j]`` (observer m, padded to n), the
        evaluation filters ``<prefix>_filter[k]`` (observer-major, one per
        residual component), ``<prefix>_evidence[m]`` (time above
        threshold while enabled), ``<prefix>_age[m]`` (time since
        observer m fired) and ``<prefix>_enabled`` (time since
        enabled).  Attributes ``observers`` (the isolable
        `design.IsolationObserver` list, in the order of the outputs),
        ``faulty_sets``, ``thresholds`` (M x Q) and ``hold``; its
        declarations (``block.ftc``, `ftc.protocol`) are those of
        `create_detection_iosystem`, with the bank's sensors.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> bank = design.isolation_bank(model, faults=2, decay=0.02,
    ...                              lipschitz=0.01, active=0.0)
    >>> iso = ftc.create_isolation_iosystem(model, bank, thresholds=0.5)
    >>> iso.nstates, len(iso.faulty_sets), iso.output_labels[-2:]
    (81, 10, ['iso_set', 'iso_status'])
    """
    _check_model(model)
    if enable is not None and not isinstance(enable, str):
        raise TypeError(f"'enable' must be a signal name, got {enable!r}")
    if not isinstance(bank, _design.IsolationBank):
        raise TypeError("'bank' must be a design.IsolationBank")
    observers = [o for o in bank if o.isolable]
    if not observers:
        raise ValueError("'bank' has no isolable observer")
    n, p, r, nu = model.nstates, model.noutputs, model.nrules, \
        model.ninputs
    if len(bank.labels) != p:
        raise ValueError(f"'bank' was designed for {len(bank.labels)} "
                         f"outputs, 'model' has {p}")
    M = len(observers)
    for obs in observers:
        if len(obs.result.gains['H']) != r:
            raise ValueError(f"observer {obs.name} has "
                             f"{len(obs.result.gains['H'])} gains, 'model' "
                             f"has {r} rules")
    J, per_channel = _thresholds(observers, thresholds, p)
    ev = evaluation if isinstance(evaluation, Evaluation) else \
        Evaluation(evaluation, tau)
    mean = mean_thresholds is not None
    if mean:
        if not per_channel:
            raise ValueError("'mean_thresholds' needs thresholds per channel "
                             "(a mapping), not the paper's epsilon")
        if adaptive is not None:
            raise ValueError("'mean_thresholds' and 'adaptive' cannot be "
                             "combined")
        if ev.kind == 'raw':
            raise ValueError("'mean_thresholds' needs a filtered "
                             "'evaluation' ('rms' or 'lowpass'), not 'raw'")
        Jm = _thresholds(observers, mean_thresholds, p, 'mean_thresholds')[0]
    expected = _per_observer(signatures, 'signatures', observers, p)
    times = _per_observer(response_times, 'response_times', observers, p)
    Q = J.shape[1]
    adapt = _adaptive(adaptive, observers, n, p, per_channel, J)
    if mean:
        # One table: the evaluation's columns, then the mean test's.
        J = np.hstack([J, Jm])
    Jinv = np.where(np.isfinite(J), 1.0 / J, 0.0)    # ignored channels: 0
    if not (np.isfinite(hold) and hold > 0):
        raise ValueError(f"'hold' must be positive, got {hold}")
    settle = float(hold if settle is None else settle)
    if not (np.isfinite(settle) and settle >= 0):
        raise ValueError(f"'settle' must be nonnegative, got {settle}")
    if not (np.isfinite(decision_margin) and decision_margin >= 0):
        raise ValueError(f"'decision_margin' must be nonnegative, got "
                         f"{decision_margin}")
    Pi = np.zeros((M, n, n))
    R = np.zeros((M, n, n))
    H = np.zeros((M, r, n, p))
    # Unknown-input observers: xhat = R z + H_u y, dz = Pi T f + H e
    # (T = I, H_u = 0 for the others).
    Tu = np.broadcast_to(np.eye(n), (M, n, n)).copy()
    Hu = np.zeros((M, n, p))
    kept = np.zeros((M, p), dtype=bool)
    for m, obs in enumerate(observers):
        res = obs.result
        P_, R_ = res.info['projection'], res.info['reconstruction']
        k = P_.shape[0]
        Pi[m, :k] = P_
        R[m, :, :k] = R_
        cols = list(obs.kept)
        kept[m, cols] = True
        for i, Hi in enumerate(res.gains['H']):
            H[m, i, :k][:, cols] = Hi
        if 'input_gain' in res.info:
            Tu[m] = res.info['input_transform']
            Hu[m][:, cols] = res.info['input_gain']
    decoupled = bool(np.any(Hu))
    PiT = np.matmul(Pi, Tu)
    meas = _measurements(model, measurements)
    measured = _premise_source(model, premise)
    # Filters per observer: the evaluation's, then the mean test's.
    F = ev.nstates(Q) + (p if mean else 0)
    nev = M * F
    base = M * n + nev          # start of the evidence states
    ien = base + 2 * M          # the enable clock
    # The adaptive thresholds' states, after the enable clock: the
    # envelopes' filters (M, n, L), then the bound's evaluation (M, Q).
    nz = 0 if adapt is None else adapt[0].size * n
    nab = 0 if adapt is None else ev.nstates(M * Q)

    # Composite per-observer, per-rule matrices on w_m = [z_m; u; 1]:
    # dz_m = sum_i h_mi (Pi_m [A_i R_m | B_i | a_i] w_m + H_mi K_m E_m) and
    # E_m = sum_i h_mi [C_i R_m | D_i | c_i] w_m - y_f (K_m: kept sensors).
    # With decoupling, f_TS(xhat) also reads y through A_i H_u y: the
    # matrices P1y, Qy (and PiAsHu) on y.
    W = n + nu + 1
    P1 = np.zeros((M, r, n, W))
    Qc = np.zeros((M, r, p, W))
    P1y = np.zeros((M, r, n, p))
    Qy = np.zeros((M, r, p, p))
    for i in range(r):
        Mi, Ni = model.rule_matrices[i], model.output_matrices[i]
        P1[:, i] = np.concatenate([
            np.matmul(PiT, np.matmul(Mi[:, :n], R)),
            np.broadcast_to(np.matmul(PiT, Mi[:, n:]), (M, n, nu + 1))],
            axis=2)
        Qc[:, i] = np.concatenate([
            np.matmul(Ni[:, :n], R),
            np.broadcast_to(Ni[:, n:], (M, p, nu + 1))], axis=2)
        P1y[:, i] = np.matmul(PiT, np.matmul(Mi[:, :n], Hu))
        Qy[:, i] = np.matmul(Ni[:, :n], Hu)
    HK = H * kept[:, None, None, :]
    P1f, Qf = P1.reshape(M, r, n * W), Qc.reshape(M, r, p * W)
    P1yf, Qyf = P1y.reshape(M, r, n * p), Qy.reshape(M, r, p * p)
    HKf = HK.reshape(M, r, n * p)
    if model.structure is not None:
        A_s, B_s, _ = model.structure_matrices
        PiAsR = np.matmul(PiT, np.matmul(A_s, R))
        PiAsHu = np.matmul(PiT, np.matmul(A_s, Hu))
        PiBs = np.matmul(PiT, B_s)
        Pias = PiT @ model.structure.a_s

    def components(E):
        # Residual components per observer, any trailing axes: the kept
        # channels' magnitudes, or the kept channels' norm (paper form).
        if per_channel:
            return np.abs(E) * kept.reshape(kept.shape + (1,) * (E.ndim - 2))
        k_ = kept.reshape(kept.shape + (1,) * (E.ndim - 2))
        return np.sqrt((E * E * k_).sum(axis=1, keepdims=True))

    cand = candidate_sets(kept, bank.nfaults, expected, times)
    delays = _kernel.response_delays(cand[3], cand[4])
    full = (1 << p) - 1
    decisions = {}

    def decide(evidence, age, enabled):
        # The decision at each time from the clocks (`_kernel`'s law).
        # Between two events the firing history is the same and so is the
        # decision: it is keyed by the pattern, the events' order, which
        # the clocks' offsets from the enable clock fix, and the response
        # times each firing has passed.
        fired = evidence >= hold
        settled = fired & (age >= settle)
        ready = enabled >= hold
        mask = np.zeros(enabled.shape, dtype=int)
        status = np.zeros(enabled.shape, dtype=int)
        for k in np.flatnonzero(fired.any(axis=0) & ready):
            f = fired[:, k]
            key = (f.tobytes(), settled[:, k].tobytes(), tuple(np.round(
                (age[f, k] - enabled[k]), 9)), np.searchsorted(
                    delays, age[f, k] + 1e-9, side='right').tobytes())
            if key not in decisions:
                decisions[key] = _kernel.refined_decision(
                    np.ascontiguousarray(evidence[:, k]),
                    np.ascontiguousarray(age[:, k]), float(enabled[k]),
                    float(hold), settle, bool(refine), *cand, delays, kept,
                    full, float(decision_margin))
            mask[k], status[k] = decisions[key]
        return mask, status

    def evaluated(raw, filt):
        # Evaluated channels (M, Q or Q + p, ...) from the filters (M, F,
        # ...): the evaluation's, then the mean test's magnitudes.
        if not nev:
            return raw
        val = ev.value(filt[:, :Q], raw)
        return np.concatenate([val, np.abs(filt[:, Q:])], axis=1) if mean \
            else val

    def law(raw, filt, evidence, age, enabled, Jinv_t):
        # The block's output law over a trailing time axis: evaluated
        # residuals against thresholds, latched firing, the decision.
        val = evaluated(raw, filt)
        ratio = np.max(val * Jinv_t, axis=1)                        # M, T
        mask, status = decide(evidence, age, np.asarray(enabled, float))
        return ratio, evidence >= hold, mask, status

    def scaled_bound(x):
        # The envelopes' bound over its scale, at states x (any trailing
        # time axis), before the evaluation.
        rates, gain, _, _, scale = adapt
        zs = x[ien + 1:ien + 1 + nz].reshape((M, n, rates.shape[1]) +
                                             x.shape[1:])
        return np.einsum('mjkl,mkl...->mj...', gain, zs) / scale.reshape(
            scale.shape + (1,) * (x.ndim - 1))

    def limits(x):
        # Thresholds at states x (trailing time axis): the constant ones,
        # plus the margin times the evaluated model-error bound.
        if adapt is None:
            return J[:, :, None]
        margin, scale = adapt[3], adapt[4]
        tail = (1,) * (x.ndim - 1)
        b = scaled_bound(x)
        if nab:
            b = ev.value(x[ien + 1 + nz:ien + 1 + nz + nab].reshape(
                (M, Q) + x.shape[1:]), b)
        return J.reshape(J.shape + tail) + margin * scale.reshape(
            scale.shape + tail) * b

    def inverse_limits(x):
        # 1 / thresholds; ignored channels (infinite thresholds) weigh 0.
        if adapt is None:
            return Jinv[:, :, None]
        Jt = limits(x)
        return np.where(np.isfinite(Jt), 1.0 / Jt, 0.0)

    Cc = model.common_output_matrix

    def _errors(t, x, u):
        Z = x[:M * n].reshape(M, n)
        y = u[nu:]
        X = np.matmul(R, Z[:, :, None])[:, :, 0] + Hu @ y
        if measured:
            h = model.grades(np.where(kept, y, X))
        else:
            h = model.grades(X)
        if Cc is not None:
            # One output map y = C x for every rule: no blending.
            E = X @ Cc.T - y
        else:
            w = np.concatenate([Z, np.broadcast_to(
                np.concatenate([u[:nu], [1.0]]), (M, nu + 1))], axis=1)
            Qb = np.matmul(h[:, None, :], Qf).reshape(M, p, W)
            E = np.matmul(Qb, w[:, :, None])[:, :, 0] - y
            if decoupled:
                E = E + np.matmul(h[:, None, :], Qyf).reshape(M, p, p) @ y
        return Z, X, h, E, components(E[:, :, None])[:, :, 0]

    memo = residual_memo(_errors, model, nu)
    ny = nu + p                 # an `enable` input comes after these

    def errors(t, x, u):
        return memo(t, x, u[:ny])

    def upd(t, x, u, params):
        Z, X, h, E, raw = errors(t, x, u)
        # The memo ignores the control input (E does not depend on it
        # without D_i); the state update does, so w is formed here.
        w = np.concatenate([Z, np.broadcast_to(
            np.concatenate([u[:nu], [1.0]]), (M, nu + 1))], axis=1)
        P1b = np.matmul(h[:, None, :], P1f).reshape(M, n, W)
        HKb = np.matmul(h[:, None, :], HKf).reshape(M, n, p)
        dZ = np.matmul(P1b, w[:, :, None])[:, :, 0] + \
            np.matmul(HKb, E[:, :, None])[:, :, 0]
        y = u[nu:ny]
        if decoupled:
            dZ = dZ + np.matmul(h[:, None, :], P1yf).reshape(M, n, p) @ y
        if model.structure is not None:
            s = model.activation(t, u, params)
            if s:
                dZ = dZ + s * (np.matmul(PiAsR, w[:, :n, None])[:, :, 0] +
                               PiAsHu @ y + PiBs @ u[:nu] + Pias)
        for i, g in model.nonlinear_terms:
            gv = np.asarray(g(X, t), dtype=float)
            if gv.shape != X.shape:
                gv = np.stack([np.asarray(g(xm, t), dtype=float)
                               for xm in X])
            dZ = dZ + h[:, i:i + 1] * np.matmul(PiT, gv[:, :, None])[:, :, 0]
        on = enable is None or u[ny] > 0.5
        parts = [dZ.reshape(-1)]
        filt = x[M * n:base].reshape(M, F)
        if mean:
            # The evaluation's filters, then the signed residual of the
            # kept sensors, low-passed.
            parts.append(np.hstack([
                ev.derivative(filt[:, :Q].reshape(-1), raw.reshape(-1))
                .reshape(M, Q), (E * kept - filt[:, Q:]) / ev.tau])
                .reshape(-1))
        elif nev:
            parts.append(ev.derivative(x[M * n:base], raw.reshape(-1)))
        if on:
            val = evaluated(raw, filt)
            above = np.any(val > limits(x[:, None])[:, :, 0], axis=1)
            parts.append(above.astype(float))
        else:
            parts.append(np.zeros(M))
        parts.append((x[base:base + M] >= hold).astype(float))
        parts.append([1.0 if on else 0.0])
        if adapt is not None:
            rates, size = adapt[0], adapt[2]
            Ws = np.asarray(size(t, y, u[:nu]), dtype=float)
            if Ws.shape != (M, n):
                raise ValueError(f"the adaptive size gave shape {Ws.shape}, "
                                 f"not ({M}, {n})")
            zs = x[ien + 1:ien + 1 + nz].reshape(M, n, rates.shape[1])
            parts.append((Ws[:, :, None] - rates[:, None, :] * zs).reshape(-1))
            if nab:
                parts.append(ev.derivative(
                    x[ien + 1 + nz:ien + 1 + nz + nab],
                    scaled_bound(x).reshape(-1)))
        return np.concatenate(parts)

    def out(t, x, u, params):
        raw = errors(t, x, u)[4]
        ratio, fired, mask, status = law(
            raw[:, :, None], x[M * n:base].reshape(M, F, 1),
            x[base:base + M, None], x[base + M:base + 2 * M, None],
            x[ien:ien + 1], inverse_limits(x[:, None]))
        return np.concatenate([ratio[:, 0], fired[:, 0].astype(float),
                               [float(mask[0]), float(status[0])]])

    def bulk(T, Xs, Us, params):
        # The outputs at all times at once (the fused path's bulk pass).
        if Cc is None:
            return np.stack([out(t, Xs[:, j], Us[:, j], params)
                             for j, t in enumerate(T)], axis=1)
        Z = Xs[:M * n].reshape(M, n, -1)
        Y = Us[nu:nu + p]
        X = np.einsum('mab,mbt->mat', R, Z) + np.einsum('map,pt->mat', Hu, Y)
        E = np.einsum('ij,mjt->mit', Cc, X) - Y[None]
        ratio, fired, mask, status = law(
            components(E), Xs[M * n:base].reshape(M, F, -1),
            Xs[base:base + M], Xs[base + M:base + 2 * M], Xs[ien],
            inverse_limits(Xs))
        return np.vstack([ratio, fired.astype(float), mask[None],
                          status[None]]).astype(float)

    labels = [f"{prefix}_r[{m}]" for m in range(M)] + \
        [f"{prefix}_fired[{m}]" for m in range(M)] + \
        [f"{prefix}_set", f"{prefix}_status"]
    states = [f"{prefix}_z{m}[{j}]" for m in range(M) for j in range(n)]
    states += [f"{prefix}_filter[{j}]" for j in range(nev)]
    states += [f"{prefix}_evidence[{m}]" for m in range(M)]
    states += [f"{prefix}_age[{m}]" for m in range(M)]
    states += [f"{prefix}_enabled"]
    states += [f"{prefix}_adapt[{k}]" for k in range(nz + nab)]
    gate = [enable] if enable is not None else []
    blk = ct.nlsys(upd, out, inputs=list(model.input_labels) + meas + gate,
                   states=states, outputs=labels, name=name,
                   params=dict(model.params))
    blk.observers = observers
    blk.faulty_sets = [o.faulty for o in observers]
    blk.projections = Pi
    blk.thresholds = J
    # Per channel, the ratios the output law takes the largest of
    # (`bank_channels`), from the filters (M, F, T); constant thresholds
    # only (the adaptive ones need the whole state).
    blk.channel_ratios = lambda filt: evaluated(None, filt) * Jinv[:, :, None]
    blk.hold = hold

    def initial_state(x0, y0=None, yd=None):
        """Observers started at the plant's state x0 (r(0) = 0: with the
        model's own output there)."""
        x0 = np.asarray(x0, dtype=float)
        y_model = model.output(0.0, x0, np.zeros(nu))
        z0 = np.einsum('mab,mb->ma', Pi, x0[None] - Hu @ y_model)
        return np.concatenate([z0.reshape(-1),
                               np.zeros(nev + 2 * M + 1 + nz + nab)])
    has_d = any(np.any(rule.D) for rule in model.rules)
    return attach(
        blk, feedthrough=meas + (list(model.input_labels) if has_d else []),
        bulk_output=bulk, initial_state=initial_state, sensors=bank.labels,
        model=model, sampled=dict(
            premise=premise, evaluation=ev, observers=observers,
            reconstruction=R, input_gain=Hu, kept=kept, thresholds=J,
            expected=expected, times=times, nfaults=bank.nfaults,
            margin=decision_margin,
            refine=bool(refine), hold=hold, settle=settle,
            per_channel=per_channel, enable=enable,
            adaptive=adapt is not None))


def bank_channels(resp, block):
    """Each bank observer's evaluated residual per sensor, over its
    threshold, read back from a response's states.

    The block fires an observer when any of its channels is over its
    threshold; which channels are over says more.  A sensor fault enters
    the faulty sensor's own residual at once (``y`` is read directly),
    and the other channels only through the observer's dynamics, so the
    channels that cross first locate the fault among the sensors an
    observer keeps.  The values are the block's own (its evaluation of
    its filter states, `Evaluation.value`, and with the mean test the
    larger of the two tests' ratios).

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of a loop with `block` (its states returned), or of the
        block alone.
    block : control.NonlinearIOSystem
        An `ftc.create_isolation_iosystem` block with thresholds per
        channel and without `adaptive` thresholds (those move with the
        run).

    Returns
    -------
    ndarray, shape (M, p, T)
        Observer m's channel j over its threshold at each time; NaN for
        a sensor it ignores.

    Raises
    ------
    ValueError
        A block with the paper's single threshold (no channels), with
        adaptive thresholds, a response without the block's filter states,
        or without the filters (the ``'raw'`` evaluation).

    Examples
    --------
    The teaching model's bank with thresholds 1, 1 and 2 on the sensors
    each observer keeps; the first observer ignores sensors 0 and 1, and
    its RMS filters (squares of the residuals) hold 0.25 on sensor 2 and
    4 on sensor 4: channel 2 at half its threshold, channel 4 at it.

    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> bank = design.isolation_bank(model, faults=2, decay=0.02,
    ...                              lipschitz=0.01, active=0.0)
    >>> J = {o.faulty: [1.0, 1.0, 2.0] for o in bank if o.isolable}
    >>> iso = ftc.create_isolation_iosystem(model, bank, J)
    >>> labels = list(iso.state_labels)
    >>> x = np.zeros((iso.nstates, 1))
    >>> x[labels.index('iso_filter[2]')] = 0.25
    >>> x[labels.index('iso_filter[4]')] = 4.0
    >>> resp = ct.TimeResponseData([0.0], np.zeros((iso.noutputs, 1)),
    ...                            states=x, state_labels=labels,
    ...                            issiso=False)
    >>> r = ftc.bank_channels(resp, iso)
    >>> iso.faulty_sets[0], r.shape, r[0, :, 0].tolist()
    ((0, 1), (10, 5, 1), [nan, nan, 0.5, 0.0, 1.0])
    """
    info = block_info(block).sampled
    if not info['per_channel']:
        raise ValueError("'block' has the paper's single threshold per "
                         "observer: its residuals have no channels")
    if info['adaptive']:
        raise ValueError("'block' has adaptive thresholds: they move with "
                         "the run and are not read back here")
    kept = info['kept']
    M, p = kept.shape
    if info['evaluation'].kind == 'raw':
        raise ValueError("'block' evaluates its raw residuals: there are no "
                         "filter states to read back")
    prefix = block.output_labels[0].rsplit('_r[', 1)[0]
    names = [n for n in block.state_labels
             if n.startswith(f"{prefix}_filter[")]
    states = list(resp.state_labels or [])
    if all(f"{block.name}_{n}" in states for n in names):
        names = [f"{block.name}_{n}" for n in names]
    elif not all(n in states for n in names):
        raise ValueError(f"the response has no states of block "
                         f"{block.name!r} ({names[0]!r})")
    X = np.asarray(resp.states).reshape(len(states), -1)
    filt = X[[states.index(n) for n in names]].reshape(M, -1, X.shape[1])
    ratio = block.channel_ratios(filt)
    if ratio.shape[1] > p:
        # With the mean test, a channel is over when either test is.
        ratio = np.maximum(ratio[:, :p], ratio[:, p:])
    return np.where(kept[:, :, None], ratio, np.nan)
