"""The design conditions of a case-study run, as LaTeX for the report.

Each family of designs (`design.nominal_controller`,
`design.lipschitz_observer`, `design.isolation_bank`,
`design.augmented_observer`, `design.pi_observer`,
`design.ftc_conditions`) and the thresholds (`design.threshold`,
`design.residual_bound`) is stated as the code solves it: the consistent
and bilinearity-free forms recorded in ``docs/departures.md`` (D7, D8,
D10, D11, D14, D29, D30), not as printed in the paper.  What depends on
the run (the structure activations, whether the model carries the
nonlinear terms g_i, decoupling or attenuation of the disturbance, the
threshold rule) is read from the case.

The strings are TeX for KaTeX: display equations are bare TeX, the prose
marks inline mathematics with ``\\( ... \\)``; the report renders both
offline with the KaTeX copy bundled in ``templates/katex``.
"""

from __future__ import annotations

import re
from types import SimpleNamespace
from typing import Any

from design import set_name as design_set_name

__all__ = ['design_equations', 'threshold_equations']

#: A block of the report: title, prose, display equations, symbols.
Section = dict[str, Any]

_HE = r"\operatorname{He}"


def _s_text(values: list[float]) -> str:
    if values == [0.0]:
        return (r"no variable structure in this run: \(s = 0\), the "
                r"\(A_s, B_s\) terms vanish")
    if len(values) == 1:
        return (r"imposed with the structure terms, \(s = 1\) (the "
                r"paper designs with \(A_i + A_s\))")
    return (r"imposed at both activations \(s \in \{0, 1\}\), before and "
            r"after the switch (rows <b>R1@0</b>, <b>R1@1</b> of the table)")


def _lipschitz(on: bool, P: str, G: str) -> tuple[str, str, str]:
    """Top-left term, off-diagonal column and the bottom-right block of
    the Lipschitz rows (empty strings without nonlinear terms)."""
    if not on:
        return '', '', ''
    return (r" + \kappa \mu_i^2 W_i", P + G, r"-\kappa I")


#: The nonlinear term and its Lipschitz bound (Lemma 1 of the paper).
_G_SYMBOL = (r"g_i = E_i \varphi_i(G_i x),\ \mu_i, W_i",
             r"the rule's nonlinear term: \(\varphi_i\) is "
             r"\(\mu_i\)-Lipschitz; \(W_i = G_i^{\top} G_i\) in the "
             r"condition's coordinates")


def _block(top: str, col: str, corner: str) -> str:
    if not col:
        return top + r" \prec 0"
    return (r"\begin{bmatrix} " + top + r" & " + col + r" \\ (\ast) & "
            + corner + r" \end{bmatrix} \prec 0")


_SEPARATOR = re.compile(r",?\s*\\qquad\s*")


def _parts(blocks: list[Section]) -> list[Section]:
    """Each display equation as its relations (split at ``\\qquad``), so
    that a narrow page wraps them instead of cutting them."""
    for b in blocks:
        b['display'] = [[p.strip() for p in _SEPARATOR.split(eq) if p.strip()]
                        for eq in b['display']]
    return blocks


def design_equations(case: SimpleNamespace) -> list[Section]:
    """The conditions of every design family of `case`, as report blocks.

    Parameters
    ----------
    case : types.SimpleNamespace
        A `ftc.hfv.run_case` case (``scenario``, ``model``, ``method``).

    Returns
    -------
    list of dict
        One block per family: ``key`` (the design's name in the table),
        ``title``, ``lead`` (prose with inline TeX), ``display`` (the
        display equations, each a list of TeX relations), ``symbols`` (pairs of TeX symbol and
        meaning) and ``note``.
    """
    sc = case.scenario
    md = case.method
    switched = sc['structure']['kind'] != 'none'
    act = [1.0] if switched else [0.0]
    both = [0.0, 1.0] if switched else [0.0]
    lip = any(bool(r.lipschitz) for r in case.model.rules)
    # The residual generators run on the T-S model without the curvature
    # terms (ftc.hfv.casestudy.design_case).
    lip_res = lip and not sc['model'].get('curvature')
    As = r"(A_i + s A_s)"
    Bs = r"(B_i + s B_s)"
    blocks = []

    blocks.append(dict(
        key='theorem1', title="Theorem 1 (eq. 15): the nominal controller",
        lead=(r"The paper's condition is bilinear in \((K_i, P_c)\) "
              r"(departure D7). The code solves its congruence with "
              r"\(\operatorname{diag}(X, X)\), \(X = P_c^{-1}\), "
              r"\(M_i = K_i X\), \(\hat G = X G X\), for every rule \(i\); "
              + _s_text(act) + r". It is a feasibility problem (no "
              r"objective); the original (15) is then evaluated with numpy "
              r"at the recovered values."),
        display=[
            r"\begin{bmatrix} " + _HE + r"(\tilde T_i) & -\tilde T_i^{\top}"
            r" \\ -\tilde T_i & \hat G - 2X \end{bmatrix} \prec 0, \qquad "
            r"\tilde T_i = " + As + r"X - " + Bs + r"M_i, \qquad "
            r"X \succeq I, \quad \hat G \succ 0",
            r"K_i = M_i X^{-1}, \quad P_c = X^{-1}, \quad G = P_c \hat G P_c,"
            r" \qquad \Pi_i = \begin{bmatrix} " + _HE + r"(P_c T_i) & "
            r"-T_i^{\top} P_c \\ -P_c T_i & G - 2 P_c \end{bmatrix} \prec 0,"
            r" \qquad T_i = " + As + r" - " + Bs + r"K_i",
            r"u = -K_i\, x \text{ (deviations, per rule)}, \qquad "
            r"\lVert e \rVert^2 \le \eta_1 / \varepsilon_i, \qquad "
            r"\eta_1 = g_1^2\, \lambda_{\max}(\Gamma_1^{-1} G^{-1} "
            r"\Gamma_1^{-1}), \quad \varepsilon_i = \lambda_{\min}(-\Pi_i)",
        ],
        symbols=[
            (r"A_i, B_i", "the local model of rule i (deviations from the "
             "trim)"),
            (r"A_s, B_s;\ s", "the variable-structure terms and their "
             "activation (0 before the switch, 1 after it)"),
            (r"X, M_i, \hat G", "the decision variables"),
            (r"\operatorname{He}(T)", r"\(T + T^{\top}\)"),
            (r"\eta_1, \varepsilon_i", "the ultimate bound of the tracking "
             "error, eqs. (24)-(28)"),
        ],
        note=''))

    det = md.detection
    det_mode = 'plain'
    if det is not None and 'input_gain' in det.info:
        det_mode = 'decoupled'
    elif det is not None and 'attenuation' in det.info:
        det_mode = 'attenuated'
    # With unknown-input decoupling the gains are designed for T A_i.
    Ad = r"T" + As if det_mode == 'decoupled' else As
    top = (_HE + r"\big(P" + Ad + r" + Y_i C_i\big) + 2\alpha P")
    lt, col, corner = _lipschitz(lip_res, 'P E_i', '')
    obs_lmi = _block(top + lt, col, corner)
    common = [
        r"\begin{bmatrix} \rho I & Y_i^{\top} \\ Y_i & \rho I "
        r"\end{bmatrix} \succeq 0, \qquad I \preceq P \preceq \bar p\, I, "
        r"\qquad " + _HE + r"\big(P" + Ad + r" + Y_i C_i\big) + 2 r P "
        r"\succeq 0, \qquad \min\ \rho + \bar p",
        r"H_i = P^{-1} Y_i, \qquad \dot{\hat x} = \textstyle\sum_i h_i "
        r"\big[" + As + r"\hat x + " + Bs + r"u"
        + (r" + g_i(\hat x)" if lip_res else "")
        + r" + H_i(\hat y - y)\big], \qquad r = \hat y - y",
    ]
    if sc['diagnosis'].get('max_rate') is None:
        common[0] = common[0].replace(
            r" \qquad " + _HE + r"\big(P" + Ad + r" + Y_i C_i\big) + 2 r P "
            r"\succeq 0,", "")
    attenuate = (
        r"\begin{bmatrix} " + _HE + r"\big(P" + Ad + r" + Y_i C_i\big) + "
        r"2\alpha P + C_z^{\top} C_z & -P D \\ -D^{\top} P & -\gamma I "
        r"\end{bmatrix} \prec 0, \qquad C_z = \operatorname{diag}"
        r"(f_{\min})^{-1} C, \qquad \min\ \rho + \bar p + \gamma")
    decouple = (
        r"\hat x = z + H_u y, \qquad H_u = D (C D)^{+}, \qquad T = I - H_u C,"
        r" \qquad \dot e = \big(T" + As + r" + H_i C\big) e \text{ whatever "
        r"} d \text{ does,} \qquad T D = 0")
    disp = [obs_lmi] + common
    mode_text = {
        'plain': r"The disturbance is not treated (the paper's design).",
        'decoupled': (r"The disturbance is removed exactly in this run: "
                      r"the used sensors see it (\(\operatorname{rank}(CD) "
                      r"= \operatorname{rank}(D)\)), so the observer is an "
                      r"unknown-input observer designed for \((T A_i, C)\)"
                      r" (departure D30)."),
        'attenuated': (r"The disturbance cannot be removed here; the "
                       r"bounded-real block bounds the \(L_2\) gain "
                       r"\(\sqrt{\gamma}\) from \(d\) to the residual, in "
                       r"units of the smallest fault of each sensor, and "
                       r"minimises it with the gains (departure D30)."),
    }[det_mode]
    if det_mode == 'decoupled':
        disp.append(decouple)
    elif det_mode == 'attenuated':
        disp.append(attenuate)
    obs_symbols = [
        (r"P, Y_i, \rho, \bar p", "the decision variables" +
         (r" (with \(\kappa\))" if lip_res else "")),
        (r"\alpha", f"the requested decay rate, {sc['diagnosis']['decay']:g}"
         r" 1/s: \(e^{\top} P e\) decays at least as \(e^{-2\alpha t}\)"),
        (r"r", f"the fastest admissible error mode, "
         f"{sc['diagnosis']['max_rate']:g} 1/s (max_rate)"),
        (r"C_i", "the output matrix of the sensors the observer uses"),
        (r"h_i", "the normalised firing grade of rule i"),
    ]
    if lip_res:
        obs_symbols.append(_G_SYMBOL)
    obs_symbols.append((r"D, f_{\min}", "the disturbance direction and the "
                        "smallest fault of interest per sensor"))
    blocks.append(dict(
        key='theorem2',
        title="Theorem 2 (eq. 32): the detection observer",
        lead=(r"The grade-free form of eq. (32): each rule's block on its "
              r"own, with \(Q = 2\alpha P\) (departure D8), "
              + _s_text(act) + r". The objective keeps the gains and the "
              r"conditioning of \(P\) small, and the modes no faster than "
              r"\(r\). " + mode_text + (
                  "" if lip_res else r" The residual generators use the "
                  r"T-S model without nonlinear terms: the \(\kappa\) rows "
                  r"of Lemma 1 are absent.")),
        display=disp, symbols=obs_symbols,
        note=r"All the LMIs are solved in scaled coordinates "
             r"(\(x = S_x x_s\), \(y = S_y y_s\)); the gains are returned "
             r"in the model's units."))

    counts = {}
    if md.bank is not None:
        for o in md.bank.observers:
            info = o.result.info if o.result is not None else {}
            how = ('not isolable' if o.result is None else
                   'decoupled' if 'input_gain' in info else
                   'attenuated' if 'attenuation' in info else 'plain')
            counts[how] = counts.get(how, 0) + 1
            if o.method == 'observable part':
                counts['reduced'] = counts.get('reduced', 0) + 1
    nbank = len(md.bank.observers) if md.bank is not None else 0
    words = dict(decoupled='with the disturbance decoupled',
                 attenuated='with the disturbance attenuated',
                 reduced='on the observable part')
    made = (f"of the {nbank} observers, " + ', '.join(
        f"{n} {words.get(k, k)}" for k, n in counts.items())) \
        if counts else 'no observer'
    blocks.append(dict(
        key='isolation_bank',
        title="Eq. (51): the isolation bank",
        lead=(r"One observer per candidate set \(\{k, s\}\) of faulty "
              r"sensors: the design of Theorem 2 above with \(C_i\) "
              r"replaced by \(C_i^{ks}\), the rows of the kept sensors. "
              r"Where the kept sensors leave a mode unobservable, a mode "
              r"common to the rules and invariant under them, the observer "
              r"is designed on the observable part \(z = T x\) "
              r"(departures D9, D23). In this run: " + made + "."),
        display=[
            _block(_HE + r"\big(P_m \bar A_i + Y_i^{ks} C_i^{ks}\big) + "
                   r"2\alpha P_m" + _lipschitz(lip_res, '', '')[0],
                   _lipschitz(lip_res, 'P_m E_i', '')[1],
                   _lipschitz(lip_res, '', '')[2])
            + r", \qquad \bar A_i = " + As + r" \text{ or, reduced, } "
            r"T" + As + r"T^{\top}, \qquad C_i^{ks} \to C_i^{ks} T^{\top}",
            r"H_i^{ks} = P_m^{-1} Y_i^{ks}, \qquad r^{ks} = \hat y^{ks} - "
            r"y^{ks}: \text{ small exactly when the faults are in } "
            r"\{k, s\}",
        ],
        symbols=[
            (r"C_i^{ks}", r"\(C_i\) without the rows of sensors \(k\) "
             r"and \(s\)"),
            (r"T", "orthonormal rows spanning the observable part"),
        ],
        note="Each observer also carries the gain and rate bounds and, "
             "where applicable, the decoupling or the attenuation block of "
             "Theorem 2."))

    decided = [k for k in md.estimators if md.estimators[k] is not None]
    reduced = any(md.estimators[k].info.get('unobservable', {}).get(
        'dimension', 0) for k in decided)
    rates = sorted({md.estimators[k].info.get('rate_range', (0.0, 0.0))
                    for k in decided})
    rho_text = (r"the plain PD law (\(\rho = 0\))"
                if rates in ([], [(0.0, 0.0)]) else
                r"\(\rho\) at the vertices of its range")
    coupled = [design_set_name(k, md.labels) for k in decided
               if md.estimators[k].info.get('form') == 'coupled']
    lt, col, corner = _lipschitz(lip, 'P_1 U E_i', '')
    lt2, col2, corner2 = _lipschitz(lip, 'P_e B_e E_i', '')
    lt3, col3, corner3 = _lipschitz(lip, r'P \bar U E_i', '')
    blocks.append(dict(
        key='theorem3',
        title="Theorem 3 (eqs. 57-70): the adaptive augmented observer",
        lead=(r"For each candidate faulty set, the augmented state "
              r"\(x_{au} = [x; \bar f]\) stacks the state and the "
              r"coordinates of the sensor faults \(F_{au} \bar f\) "
              r"(the isolated directions, departure D26). \(U\) is kept in the "
              r"structural part (departure D11) and the bilinear eq. (70) "
              r"is solved in two LMI steps (departure D10): step 1 gives "
              r"\(R_i\), step 2 the adaptation gain with \(M_i\) fixed, "
              + _s_text(both) + r"; " + rho_text + "." + (
                  r" Where the pair has unobservable marginal modes, both "
                  r"steps are posed on the observable part "
                  r"\(e_o = T_o e_{au}\)." if reduced else "") + (
                  r" For the sets whose faulty sensor hides the disturbance "
                  r"(\(C_{au} U D\) loses rank: " + ', '.join(coupled)
                  + r" in this run) that block-diagonal form has no "
                  r"solution; they get the coupled Lyapunov function of "
                  r"departure D32, last lines below." if coupled else "")),
        display=[
            r"C_{au} = [C \;\; F_{au}], \qquad [U \;\; V] = (W^{\top} W)^{-1}"
            r" W^{\top}, \; W = \begin{bmatrix} E \\ C_{au} \end{bmatrix}, "
            r"\qquad U E + V C_{au} = I",
            r"M_i = U A_{au,i} - R_i C_{au}, \qquad M_s = U A_{au,s}, \qquad "
            r"\dot e_{au} = \textstyle\sum_i h_i \big[(M_i + s M_s) e_{au} "
            r"+ U \tilde g_i + U D e_d\big], \qquad \dot{\hat d} = -(1 + "
            r"\rho)\, \Gamma_2 (e_y + \dot e_y)",
            r"\text{step 1: } " + _block(
                _HE + r"\big(P_1 (U A_{au,i} + s U A_{au,s}) - Z_i C_{au}"
                r"\big) + 2\alpha P_1" + lt, col, corner)
            + r", \qquad R_i = P_1^{-1} Z_i",
            r"\text{step 2: } " + _block(
                _HE + r"(P_e A_e) + \operatorname{diag}(0, \tau I) + \tau I"
                + lt2, col2, corner2)
            + r", \qquad P_e = \operatorname{diag}(P_1, I), \quad "
            r"\max\ \tau",
            r"A_e = \begin{bmatrix} M_i + s M_s & U D \\ -(1+\rho)\Gamma_2 "
            r"C_{au}(I + M_i + s M_s) & -(1+\rho)\Gamma_2 C_{au} U D "
            r"\end{bmatrix}, \qquad B_e = \begin{bmatrix} U \\ -(1+\rho)"
            r"\Gamma_2 C_{au} U \end{bmatrix}, \qquad \lVert \Gamma_2 "
            r"\rVert \le \bar\gamma",
        ] + ([
            r"\text{coupled (D32): } z = e_d + \Gamma_2 C_{au} e_{au}, "
            r"\qquad \dot e_{au} = (M_i' + s M_s) e_{au} + U D z + U "
            r"\tilde g_i, \quad \dot z = -\Gamma_2 C_{au} e_{au} + \dot d,"
            r" \quad M_i' = U A_{au,i} - (R_i + U D \Gamma_2) C_{au}",
            r"\text{stage 1: } \begin{bmatrix} " + _HE + r"(P \bar A_i - "
            r"Y_i \bar C) + 2\alpha P + C_z^{\top} C_z & P B_z \\ (\ast) "
            r"& -\gamma I \end{bmatrix} \prec 0" + (
                r" \text{ (with the Lipschitz rows)}" if lip else "")
            + r", \qquad \bar A_i = \begin{bmatrix} U A_{au,i} + s U "
            r"A_{au,s} & U D \\ 0 & 0 \end{bmatrix}, \quad \bar C = "
            r"[C_{au} \;\; 0], \quad B_z = \begin{bmatrix} 0 \\ I "
            r"\end{bmatrix}, \qquad \min\ \gamma + \rho",
            r"\text{stage 2, } P \text{ fixed: } " + _block(
                _HE + r"\big(P (\bar A_i - \bar L_i \bar C)\big) + 2\alpha P"
                + lt3, col3, corner3)
            + r", \qquad \bar L_i = \begin{bmatrix} R_i + U D \Gamma_2 \\ "
            r"\Gamma_2 \end{bmatrix}, \quad \lVert \bar L_i - P^{-1} Y_i "
            r"\rVert \le t, \quad \lVert \Gamma_2 \rVert \le \bar\gamma, "
            r"\qquad \min\ t",
        ] if coupled else []),
        symbols=[
            (r"E = [I \;\; 0]", "selects the state from the augmented "
             "state"),
            (r"e_{au}, e_d, e_y", "the errors of the augmented state, of "
             "the disturbance estimate and of the outputs (measured)"),
            (r"\Gamma_2", r"the adaptation gain (\(L = P_2 \Gamma_2\) is "
             r"solved for, with \(P_2 = I\))"),
            (r"\tau", "the margin maximised in step 2"),
        ] + ([(r"C_z, \gamma", r"the fault-estimate error and the bound "
               r"of the \(L_2\) gain from \(\dot d\) to it (coupled "
               r"form)")] if coupled else [])
        + ([_G_SYMBOL] if lip else []),
        note=r"Decay rate \(\alpha\) of step 1: "
             f"{sc['diagnosis']['estimator_decay']:g} 1/s."))

    diag = sc['diagnosis']
    rated = diag.get('pi_objective', 'gains') == 'disturbance'
    pair = (r"\bar A_i = \begin{bmatrix} U A_{au,i} + s U A_{au,s} & U D \\"
            r" 0 & 0 \end{bmatrix}, \quad \bar C = [C_{au} \;\; 0], \qquad ")
    gains = (r", \qquad \begin{bmatrix} R_i \\ \Gamma_{I,i} \end{bmatrix} "
             r"= P^{-1} Y_i")
    if rated:
        # The smallest L2 gain from d-dot to e_d, every mode in the disk.
        display = [
            pair + r"\begin{bmatrix} " + _HE + r"(P \bar A_i - Y_i \bar C) + "
            r"2\alpha P + C_z^{\top} C_z & P B_z \\ (\ast) & -\gamma I "
            r"\end{bmatrix} \prec 0" + (
                r" \text{ (with the Lipschitz rows)}" if lip else "")
            + r", \qquad \begin{bmatrix} -r P & P \bar A_i - Y_i \bar C \\ "
            r"(\ast) & -r P \end{bmatrix} \preceq 0, \quad P \succ 0, "
            r"\qquad \min\ \gamma" + gains,
        ]
        lead_end = (r": the smallest \(L_2\) gain \(\sqrt\gamma\) from "
                    r"\(\dot d\) to the disturbance error \(e_d\), every "
                    r"mode in the disk \(|\lambda| \le r\); a disturbance "
                    r"of frequency \(\omega\) is then estimated with an "
                    r"error of at most \(\omega \sqrt\gamma\) of its "
                    r"amplitude")
        symbols = [(r"C_z, B_z", r"\(e_d = C_z e\), \(\dot d\) enters as "
                    r"\(B_z = [0; I]\)"),
                   (r"r", "the radius of the disk of the modes")]
        note = (r"Decay rate \(\alpha\): " f"{diag['estimator_decay']:g} "
                r"1/s; radius \(r\): " f"{diag['max_rate']:g} 1/s "
                r"(diagnosis.max_rate).")
    else:
        display = [
            pair + _block(_HE + r"(P \bar A_i - Y_i \bar C) + 2\alpha P"
                          + _lipschitz(lip, '', '')[0],
                          _lipschitz(lip, r'P \bar U E_i', '')[1],
                          _lipschitz(lip, '', '')[2]) + gains,
        ]
        lead_end = (r": the smallest gains that meet the decay rate "
                    r"\(\alpha\)")
        symbols = []
        note = (r"Decay rate \(\alpha\): " f"{diag['estimator_decay']:g} "
                r"1/s.")
    blocks.append(dict(
        key='pi_observer',
        title="The PI observer (baseline)",
        lead=(r"The same augmented observer with a constant-disturbance "
              r"model: \(\dot{\hat d} = -\Gamma_I e_y\), the gains "
              r"\([R_i; \Gamma_I]\) of an observer of the pair "
              r"\((\bar A_i, \bar C)\)" + lead_end + ", " + _s_text(both)
              + "."),
        display=display,
        symbols=[(r"\Gamma_I", "the integral gain on the output error")]
        + symbols + ([(r"\bar U", r"\([U; 0]\)")] if lip else []),
        note=note))

    lt, col, corner = _lipschitz(lip, r'P_{f2} U E_i', '')
    d0 = sorted({float(r.info.get('d0', 0.0)) for r in md.ftc.values()
                 if r is not None})
    d0_text = (r" (here \(d_0 = 0\): the scenarios set \(\Gamma_3 = \Gamma_4 "
               r"= 0\))" if d0 in ([], [0.0]) else "")
    blocks.append(dict(
        key='ftc',
        title="FTC conditions (eqs. 99, 102, 104)",
        lead=(r"The Lyapunov function \(V_f = e_{yd}^{\top} P_{f1} e_{yd} + "
              r"h\, e_{au}^{\top} P_{f2} e_{au}\) (eq. 97) decreases when "
              r"(99) and (102) hold and \(h\) satisfies (104); the law "
              r"feeds back \(K_i + \Gamma_3 \hat d\, \Gamma_4\), so (102) is "
              r"imposed at \(\hat d = \pm d_0\)" + d0_text + r" (departure "
              r"D29); "
              + _s_text(act) + "."),
        display=[
            r"(99)\quad " + _block(_HE + r"\big(P_{f2}(M_i + s M_s)\big)"
                                    + lt, col, corner)
            + r", \qquad P_{f2} \succeq I",
            r"(102)\quad " + _HE + r"\Big(P_{f1}\big(" + As + r" - " + Bs
            + r"(K_i + \Gamma_3 \hat d\, \Gamma_4)\big)\Big) \preceq "
            r"-\varsigma I, \qquad 0 \prec P_{f1} \preceq I, \qquad "
            r"\max\ \varsigma",
            r"(104)\quad h \ge \max_i \frac{4 \big(\mu_i \lVert P_{f1} \Xi U"
            r" E_i \rVert \lVert G_i \rVert + \lVert P_{f1} \Xi (M_i + s M_s)"
            r" \rVert\big)^2}{\varsigma_i\, \delta_i}, \qquad "
            r"\Xi = F_{au} [0 \;\; I]",
        ],
        symbols=[
            (r"\delta_i", "the decay of the estimation part, eq. (100)"),
            (r"\varsigma_i", "the decay of the tracking part, eq. (102)"),
            (r"g_i = E_i \varphi_i(G_i x)", "the structure of the "
             "nonlinear term (none in a model without curvature terms)"),
        ],
        note=r"(99) and (104) are posed in the coordinates the estimator "
             r"was solved in (\(e_{au} = \operatorname{diag}(s)\, e_s\)) "
             r"and, with a reduced estimator, on its observable part."))
    return _parts(blocks)


def threshold_equations(case: SimpleNamespace) -> Section:
    """The threshold rule of `case`'s residual generators, as a block.

    Parameters
    ----------
    case : types.SimpleNamespace
        A `ftc.hfv.run_case` case.

    Returns
    -------
    dict
        ``title``, ``lead``, ``display``, ``symbols``, ``note`` (as the
        blocks of `design_equations`).
    """
    diag = case.scenario['diagnosis']
    evaluation = {
        'rms': (r"moving RMS: \(\tau \dot s = r^2 - s\), evaluated "
                r"residual \(\sqrt{s}\), \(\tau = " + f"{diag['tau']:g}"
                + r"\) s"),
        'lowpass': (r"low-pass filtered, \(\tau = " + f"{diag['tau']:g}"
                    + r"\) s"),
        'raw': "raw",
    }.get(diag['evaluation'], diag['evaluation'])
    paper = [
        r"J(t) = \beta J_0(t) + \varepsilon, \qquad J_0(t) = "
        r"\sqrt{\lambda_{\max}(P) / \lambda_{\min}(P)}\, \lVert r(0) "
        r"\rVert\, e^{-\lambda t / 2}, \qquad \lambda = \frac{\lambda_{\min}"
        r"(Q)}{\lambda_{\max}(P)} = \frac{2\alpha}{\operatorname{cond}(P)}",
    ]
    bounds = [
        r"\bar r_j = \bar d\, \lVert C_j e^{A_{cl} t} D \rVert_1 + "
        r"\textstyle\sum_k \bar w_k \lVert C_j e^{A_{cl} t} e_k \rVert_1 "
        r"+ q\, \sigma_j, \qquad J_j = m\, \bar r_j, \qquad "
        r"A_{cl} = A_i + s A_s + H_i C_i \ (T A_i + H_i C \text{ when "
        r"decoupled})",
        r"\lVert C_j e^{A_{cl} t} B \rVert_1 = \int_0^\infty \lvert C_j "
        r"e^{A_{cl} t} B \rvert\, dt, \qquad q = \sqrt{\chi^2_{\nu,\, 1 - "
        r"p}/\nu}, \quad \nu = 2\tau / T_s \text{ (moving RMS; a Gaussian "
        r"quantile otherwise)}",
    ]
    if diag['thresholds'] == 'bounds':
        lead = (r"Thresholds from fault-free bounds (departure D30): each "
                r"channel \(j\) of each observer's residual has its own "
                r"threshold \(J_j\), in its sensor's unit, the largest "
                r"over the rules and structure activations; the alarm "
                r"fires when the evaluated residual exceeds it. Evaluation: "
                + evaluation + r"; margin \(m = " + f"{diag['margin']:g}"
                + r"\), false-alarm probability \(p = "
                + f"{diag['false_alarm']:g}" + r"\). The paper's rule "
                r"(eq. 46, below) is the option "
                r"<code>thresholds = \"paper\"</code>.")
        display = bounds + paper
        if diag['mean_test']:
            lead += (r" Each bank channel is also tested on its mean "
                     r"(departure D46): the magnitude of the signed "
                     r"low-pass \(f_j\), \(\tau \dot f_j = r_j - f_j\), "
                     r"against its own threshold \(J^m_j\), the same sum "
                     r"through the filter with a Gaussian quantile; a "
                     r"channel is over when either test is.")
            display = bounds + [
                r"J^m_j = m \big(\bar d\, \lVert C^f_j e^{A^f t} D^f "
                r"\rVert_1 + \textstyle\sum_k \bar w_k \lVert C^f_j "
                r"e^{A^f t} e^f_k \rVert_1 + q_G\, \sigma^f_j\big), \qquad "
                r"A^f = \begin{bmatrix} A_{cl} & 0 \\ C / \tau & -I / \tau "
                r"\end{bmatrix}"] + paper
    else:
        lead = (r"The paper's threshold (eqs. 43-46), one number for the "
                r"evaluated residual norm of each observer; with the "
                r"observer started at the plant's state \(r(0) = 0\) and "
                r"\(J = \varepsilon = " + f"{diag['epsilon']:g}" + r"\) "
                r"(departure D14). Evaluation: " + evaluation + r". The "
                r"per-channel bounds (below) are the option "
                r"<code>thresholds = \"bounds\"</code>.")
        display = paper + bounds
    return _parts([dict(
        title="Thresholds", lead=lead, display=display,
        symbols=[
            (r"\bar d, \bar w_k", "bounds of the disturbance and of the "
             "model error (with the unobserved part of a reduced "
             "observer)"),
            (r"\sigma_j", "the standard deviation of the noise in channel "
             "j after the observer (a Lyapunov equation; held noise of "
             "sample time T_s read as white noise)"),
            (r"\beta, \varepsilon", f"the paper's factor and allowance "
             f"({diag['beta']:g}, {diag['epsilon']:g})"),
        ],
        note='')])[0]
