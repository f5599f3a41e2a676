"""The method's whole design set, solved once and keyed by faulty set.

`method_designs` solves, for one fuzzy model, every design the paper's
diagnosis and compensation scheme needs: the nominal controller
(Theorem 1), the detection observer (Theorem 2), the isolation bank
(eq. 51), and, for every candidate faulty sensor set, the adaptive
augmented observer (Theorem 3), the PI baseline and the FTC conditions
(eqs. 99, 102, 104).  The estimators are keyed by the faulty set itself
(a sorted tuple of output indices), never by a position in a list, so a
block that follows an isolation decision picks the design of the set
that was decided.

Every design is recorded once, with one meaning of time: ``solve_time_s``
is the wall time of the whole design call (set-up, solve and the numpy
check of every condition).  A design that is infeasible is recorded with
its error (``feasible`` False); only `InfeasibleDesignError` is taken as
infeasibility, any other error propagates.
"""

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from ._parallel import forked_map
from .analysis import diagnosability
from .compensation import ftc_conditions
from .pi_baseline import pi_observer
from .theorem3 import augmented_observer
from .models import vertices
from .nominal import nominal_controller
from .observer import isolation_bank, lipschitz_observer
from .result import InfeasibleDesignError
from .thresholds import fault_sensitivity, residual_bound

__all__ = ['MethodDesign', 'method_designs', 'fault_matrix', 'set_name']


def fault_matrix(faulty, p):
    """Output-perturbation directions F (p x k) of a faulty output set.

    Parameters
    ----------
    faulty : sequence of int
        Distinct indices of the faulty outputs; column k of F is the unit
        vector of the k-th of them.
    p : int
        Number of outputs.

    Examples
    --------
    >>> design.fault_matrix((0, 2), 5)[:, 1].tolist()
    [0.0, 0.0, 1.0, 0.0, 0.0]
    """
    faulty = tuple(int(k) for k in faulty)
    if not faulty or any(not 0 <= k < p for k in faulty) or \
            len(set(faulty)) != len(faulty):
        raise ValueError(f"'faulty' must be distinct indices of the {p} "
                         f"outputs, got {faulty!r}")
    F = np.zeros((p, len(faulty)))
    for col, k in enumerate(faulty):
        F[k, col] = 1.0
    return F


def set_name(faulty, labels):
    """``'V&h'`` for the faulty set (0, 2) of outputs ``['V', ..., 'h']``.

    Parameters
    ----------
    faulty : sequence of int
        Indices of the faulty outputs (in any order).
    labels : sequence of str
        Names of all outputs.

    Examples
    --------
    >>> design.set_name((0, 2), ['V', 'gamma', 'h'])
    'V&h'
    """
    return "&".join(labels[k] for k in sorted(faulty))


@dataclass
class MethodDesign:
    """All designs of the method for one model.

    Attributes
    ----------
    nominal, detection : DesignResult or None
        Theorem 1 and Theorem 2 (None when infeasible; see `record`).
    bank : design.IsolationBank or None
    estimators, pi_observers, ftc : dict
        Faulty set (sorted tuple of output indices) -> DesignResult, or
        None for a set whose design is infeasible.
    labels : list of str
        Output (sensor) names, for the record's keys.
    record : dict
        Design name -> ``feasible``, ``margin``, ``solve_time_s``
        (``error`` when infeasible); names ``theorem1``, ``theorem2``,
        ``isolation_bank``, ``theorem3[V&h]``, ``pi_observer[V&h]``,
        ``ftc[V&h]``.
    analysis : DiagnosabilityReport or None
        What the residual generators' model lets a bank detect, isolate
        and estimate (`diagnosability`), computed before the designs.
    """
    nominal: object
    detection: object
    bank: object
    estimators: dict = field(default_factory=dict)
    pi_observers: dict = field(default_factory=dict)
    ftc: dict = field(default_factory=dict)
    labels: list = field(default_factory=list)
    record: dict = field(default_factory=dict)
    analysis: object = None

    @property
    def sets(self):
        """The candidate faulty sets, in the order they were designed."""
        return list(self.estimators)

    def key(self, faulty):
        """Normalise a faulty set given by indices or sensor names."""
        out = []
        for s in faulty:
            if isinstance(s, str):
                if s not in self.labels:
                    raise ValueError(f"unknown sensor {s!r}; the sensors "
                                     f"are {self.labels}")
                out.append(self.labels.index(s))
            else:
                out.append(int(s))
        return tuple(sorted(out))

    def estimable(self):
        """Faulty sets with a verified Theorem 3 design."""
        return [k for k, v in self.estimators.items() if v is not None]

    def residual_bounds(self, model, disturbance=None, observer_options=None,
                        **options):
        """Fault-free bounds of the detector's and every bank observer's
        residual (`residual_bound`), for thresholds per sensor.

        Parameters
        ----------
        model : IT2TSSystem
            The residual generators' design model.
        disturbance : array_like, optional
            D.
        observer_options : dict, optional
            Faulty set -> options of that bank observer's bound that
            replace or add to `options` (its own ``model_error_signals``,
            for instance: the runs with faults on its ignored sensors).
        **options
            Passed to `residual_bound` (``d_bound``, ``noise_std``,
            ``noise_sample``, ``model_error``, ``evaluation``, ``tau``,
            ``active``, ``false_alarm``, ``margin``).

        Returns
        -------
        detector : ResidualBound or None
        bank : dict
            Faulty set -> ResidualBound of the observer ignoring it.
        """
        det = None if self.detection is None else residual_bound(
            self.detection, model, disturbance, **options)
        own = {self.key(k): v for k, v in (observer_options or {}).items()}
        known = {o.faulty for o in (self.bank or []) if o.isolable}
        for k in own:
            if k not in known:
                raise ValueError(f"'observer_options' names the set "
                                 f"{set_name(k, self.labels)}, which has no "
                                 f"bank observer")
        bank = {o.faulty: residual_bound(o.result, model, disturbance,
                                         **dict(options, **own.get(o.faulty,
                                                                   {})))
                for o in (self.bank or []) if o.isolable}
        return det, bank

    def fault_signatures(self, model, bounds, fault_scale, times=False,
                         mean_bounds=None, **options):
        """The bank's fault signature with numbers (`fault_sensitivity`).

        Parameters
        ----------
        model : IT2TSSystem
            The residual generators' design model.
        bounds : dict
            Faulty set -> the thresholds of that observer (the bank part
            of `residual_bounds`).
        fault_scale : array_like
            Smallest fault of interest per sensor.
        times : bool, optional
            Also the observers' response times per sensor.
        mean_bounds : dict, optional
            Faulty set -> the thresholds of that observer's mean test
            (`residual_bounds` with ``evaluation='mean'``), tested beside
            `bounds`.
        **options
            Passed to `fault_sensitivity` (``band``, ``active``).

        Returns
        -------
        dict
            Faulty set -> sensitivity per sensor (0 for the ignored ones);
            with `times`, a pair of such dicts (sensitivities, response
            times in s).
        """
        out = {o.faulty: fault_sensitivity(
            o.result, model, bounds[o.faulty], fault_scale, times=times,
            mean_thresholds=None if mean_bounds is None else
            mean_bounds[o.faulty], **options)
               for o in (self.bank or []) if o.isolable}
        if not times:
            return out
        return ({k: v[0] for k, v in out.items()},
                {k: v[1] for k, v in out.items()})


#: Scores within this fraction of a group's best count as equal: the
#: earlier alternative wins, so a group's order states the preference.
SCORE_TIE = 0.01


def _recorded(record, key, fn, variants=None, score=None, stop=None):
    """Run a design, recording it; with `variants` (a list of option
    dicts), the first variant that is feasible wins and the record says
    which, with the errors of those tried before it.  A variant may also
    be a list of option dicts, a group: its members are solved in order
    until ``stop(result)`` holds for a feasible one (then the rest of its
    kind, `_kind`, is skipped), and the feasible one
    with the smallest ``score(result)`` wins (within `SCORE_TIE`, the
    earlier; without `score`, the first feasible one); the record keeps
    every member's score (None where infeasible, not solved or without a
    finite score)."""
    start = time.perf_counter()
    tried = []
    for k, opts in enumerate(variants or [{}]):
        group = opts if isinstance(opts, list) else [opts]
        ranked = score is not None and len(group) > 1
        found, scores, done = [], [], set()
        for member in group:
            if _kind(member) in done:
                scores.append(None)
                continue
            try:
                res = fn(**member)
            except InfeasibleDesignError as exc:
                tried.append(str(exc))
                scores.append(None)
                continue
            value = float(score(res)) if ranked else 0.0
            scores.append(value if ranked and np.isfinite(value) else None)
            if not np.isfinite(value):
                value = np.inf          # nothing to rank by: last

            found.append((value, member, res))
            if not ranked:
                break
            if stop is not None and stop(res):
                # The stop ends the search among the members of its kind;
                # Theorem 3's Kalman first stages are still tried.
                done.add(_kind(member))
        if not found:
            continue
        scores += [None] * (len(group) - len(scores))
        best = min(value for value, _, _ in found)
        _, member, res = next(item for item in found
                              if item[0] <= best + SCORE_TIE * abs(best))
        record[key] = dict(feasible=True, margin=float(res.margin),
                           solve_time_s=time.perf_counter() - start)
        if 'form' in res.info:          # Theorem 3: which Lyapunov form
            record[key]['form'] = res.info['form']
            record[key]['first_stage'] = res.info.get('first_stage', 'lmi')
            if 'intensity' in res.info:
                record[key]['intensity'] = res.info['intensity']
        if variants is not None and len(variants) > 1:
            record[key].update(variant=k, rejected=tried)
        if 'decay' in member and variants is not None and (
                len(variants) > 1 or len(group) > 1):
            record[key]['decay'] = member['decay']
        if ranked:
            record[key].update(choice=group.index(member), scores=scores)
            if any('gamma_bound' in m or m.get('kalman') for m in group):
                record[key].update(gamma_bound=member.get('gamma_bound'),
                                   gamma_bounds=[m.get('gamma_bound')
                                                 for m in group])
            if any(m.get('kalman') for m in group):
                record[key]['intensities'] = [
                    m['kalman']['intensity'] if m.get('kalman') else None
                    for m in group]
            if 'max_modulus' in member:
                record[key].update(max_modulus=member['max_modulus'],
                                   max_moduli=[m.get('max_modulus')
                                               for m in group])
        return res
    record[key] = dict(feasible=False, margin=None,
                       solve_time_s=time.perf_counter() - start,
                       error=tried[-1] if len(tried) == 1 else
                       " | ".join(f"variant {k}: {e}"
                                  for k, e in enumerate(tried)))
    return None


def _kind(member):
    """What a group's stop ends: the members with the same first stage
    (Theorem 3's LMI or Kalman one, D47)."""
    return member.get('kalman') is not None


def _bound_not_reached(result):
    """A Theorem 3 design whose ``||Gamma_2||`` stays below its bound: a
    larger bound would give the same design (a Kalman first stage's gain
    is not set by the bound, and says nothing of it)."""
    if result.info.get('first_stage') == 'kalman':
        return False
    return result.info.get('gamma_norm', 0.0) < \
        0.99 * result.info.get('gamma_bound', np.inf)


def method_designs(model, D, faults=2, sets=None, detection_model=None,
                   nominal_options=None, detection_options=None,
                   bank_options=None, estimator_options=None,
                   pi_options=None, ftc_options=None, analysis_options=None,
                   labels=None, solver='clarabel', progress=None,
                   workers=1, estimator_score=None, pi_score=None):
    """Solve the method's design set for a fuzzy model.

    Parameters
    ----------
    model : IT2TSSystem
        Design model of the controller, the estimators and FTC.
    D : array_like, shape (n,) or (n, q)
        Disturbance input matrix.
    faults : int, optional
        m, the bank's hypothesis: observers ignore each set of m outputs.
    sets : iterable of tuple of int, optional
        Candidate faulty sets that get estimators and FTC conditions; by
        default every set of 1 to m outputs (what the bank's decision can
        name).
    detection_model : IT2TSSystem, optional
        Model of the residual generators (detector and bank), `model` by
        default; the case study passes a model without the nonlinear
        terms there.
    nominal_options, detection_options, bank_options, estimator_options, \
pi_options, ftc_options : dict, optional
        Keyword arguments of `nominal_controller`, `lipschitz_observer`,
        `isolation_bank`, `augmented_observer`, `pi_observer` and
        `ftc_conditions`.  `estimator_options` and `pi_options` may also
        be a list of dicts, variants tried in order per faulty set until
        one is feasible (for example scaled coordinates first, then the
        model's units); the record names the variant used.  A variant of
        `estimator_options` may itself be a list of dicts, alternatives
        ranked by `estimator_score`; list them by increasing
        ``gamma_bound``: once a design stays below its bound, the larger
        ones are not solved (they would give the same design).
    analysis_options : dict, optional
        Keyword arguments of `diagnosability` (its scaling above all),
        run on the residual generators' model before any design.
    labels : sequence of str, optional
        Sensor names of the outputs, for the record's keys (the model's
        output labels by default).
    solver : str, optional
    progress : callable, optional
        Called with a short message before each stage.
    workers : int, optional
        Processes that solve the faulty sets' designs side by side (forked;
        the results are those of a serial solve, and ``solve_time_s`` is
        each design's own wall time).
    estimator_score : callable, optional
        ``score(result, faulty) -> float`` of a feasible Theorem 3 design
        of the faulty set (a tuple of output indices): within a
        group of alternatives the smallest score wins (for example
        `estimator_error` of the scenario's disturbance and noise), and
        the record keeps each alternative's score (``scores``, None where
        infeasible) and the one chosen (``choice``).  Without it the first
        feasible alternative wins.
    pi_score : callable, optional
        ``score(result, faulty) -> float`` of a feasible PI baseline
        design, for `pi_options` given as groups: the members of a group
        are solved in order until one scores below 1 (or has no finite
        score: nothing to rank by), and the smallest score of those solved
        wins (for example the predicted
        disturbance-estimate error over the disturbance's RMS, where 1 is
        no better than no estimate).

    Returns
    -------
    MethodDesign

    Examples
    --------
    >>> model = ftc.examples.four_sensor_model()
    >>> md = design.method_designs(
    ...     model, [0, 0, 0, 1.0], detection_options=dict(decay=0.3),
    ...     bank_options=dict(decay=0.3), estimator_options=dict(decay=0.2),
    ...     pi_options=dict(decay=0.2), labels=['x1', 'x2', 'x3', 'x4'])
    >>> len(md.sets), md.record['theorem3[x1&x3]']['feasible']
    (10, True)
    >>> md.estimators[md.key(['x1', 'x3'])].info['faulty']
    (0, 2)
    """
    say = progress or (lambda msg: None)
    v = vertices(model, 0.0)
    if v.C[0] is None:
        raise ValueError("'model' has no output matrices C_i")
    p = v.noutputs
    if labels is None:
        labels = v.output_labels or [f"y[{k}]" for k in range(p)]
    labels = [str(s) for s in labels]
    if len(labels) != p or len(set(labels)) != p:
        raise ValueError(f"'labels' must be {p} distinct sensor names, got "
                         f"{labels!r}")
    if isinstance(faults, bool) or int(faults) != faults or \
            not 1 <= faults < p:
        raise ValueError(f"'faults' must be an integer with 1 <= m < p = "
                         f"{p}, got {faults!r}")
    faults = int(faults)
    if sets is None:
        sets = [c for m in range(1, faults + 1)
                for c in itertools.combinations(range(p), m)]
    keys = []
    for s in sets:
        key = tuple(sorted(int(k) for k in s))
        fault_matrix(key, p)            # checks the indices
        if key not in keys:
            keys.append(key)
    residual_model = model if detection_model is None else detection_model
    opts = {name: dict(val or {}) for name, val in (
        ('nominal', nominal_options), ('detection', detection_options),
        ('bank', bank_options), ('ftc', ftc_options))}
    variants = {name: [[dict(m) for m in v] if isinstance(v, list)
                       else dict(v) for v in val]
                if isinstance(val, (list, tuple)) else [dict(val or {})]
                for name, val in (('estimator', estimator_options),
                                  ('pi', pi_options))}
    for label, fn in (('estimator_score', estimator_score),
                      ('pi_score', pi_score)):
        if fn is not None and not callable(fn):
            raise TypeError(f"'{label}' must be callable as score(result, "
                            f"faulty), got {fn!r}")
    record = {}
    say("detectability, isolability and estimability")
    analysis = diagnosability(residual_model, faults=faults, labels=labels,
                              **{'disturbance': D, **(analysis_options or {})})
    say("Theorem 1 (nominal controller)")
    nominal = _recorded(record, 'theorem1', lambda: nominal_controller(
        model, solver=solver, **opts['nominal']))
    say("Theorem 2 (detection observer)")
    detection = _recorded(record, 'theorem2', lambda: lipschitz_observer(
        residual_model, solver=solver, **opts['detection']))
    say(f"eq. (51) (isolation bank, {faults} of {p} outputs)")
    start = time.perf_counter()
    bank = isolation_bank(residual_model, faults=faults, solver=solver,
                          **opts['bank'])
    record['isolation_bank'] = dict(
        feasible=bool(bank.isolable),
        solve_time_s=time.perf_counter() - start,
        margin=max((o.result.margin for o in bank if o.isolable),
                   default=None),
        observers={o.name: o.method for o in bank})
    md = MethodDesign(nominal, detection, bank, labels=labels, record=record,
                      analysis=analysis)
    say(f"Theorem 3, PI observer and FTC for {len(keys)} faulty sets")

    def designs_of(i):
        """The designs of one faulty set, and their record entries."""
        key, rec = keys[i], {}
        tag = set_name(key, labels)
        F = fault_matrix(key, p)
        est = _recorded(rec, f"theorem3[{tag}]", lambda **o:
                        augmented_observer(model, D, F=F, solver=solver, **o),
                        variants['estimator'],
                        score=None if estimator_score is None else
                        lambda res: estimator_score(res, key),
                        stop=_bound_not_reached)
        scored = {}             # each design's score, computed once

        def pi_scored(res):
            if id(res) not in scored:
                scored[id(res)] = (res, float(pi_score(res, key)))
            return scored[id(res)][1]
        pio = _recorded(rec, f"pi_observer[{tag}]", lambda **o:
                        pi_observer(model, D, F=F, solver=solver, **o),
                        variants['pi'],
                        score=None if pi_score is None else pi_scored,
                        stop=None if pi_score is None else
                        lambda res: not (np.isfinite(pi_scored(res)) and
                                         pi_scored(res) >= 1.0))
        for res in (est, pio):
            if res is not None:
                res.info['faulty'] = key
        if pio is not None and 'attenuation' in pio.info:
            # The PI baseline's L2 gain from d-dot to its disturbance
            # error (the objective 'disturbance' minimises it).
            rec[f"pi_observer[{tag}]"]['attenuation'] = \
                pio.info['attenuation']
        res = None
        if nominal is not None and est is not None:
            res = _recorded(rec, f"ftc[{tag}]", lambda:
                            ftc_conditions(model, nominal, est,
                                           solver=solver, **opts['ftc']))
            if res is not None:
                rec[f"ftc[{tag}]"]['h'] = res.info['h']
        return est, pio, res, rec
    for key, (est, pio, res, rec) in zip(keys, forked_map(
            designs_of, len(keys), workers)):
        md.estimators[key], md.pi_observers[key], md.ftc[key] = est, pio, res
        record.update(rec)
    return md
