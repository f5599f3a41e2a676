"""Scenario files: the shipped paper scenario and every kind of bad input,
through the loader and through the command line (exit code 2)."""

import subprocess
import sys

import numpy as np
import pytest

from ftc import hfv
from ftc.hfv.cli import main
from ftc.hfv.scenario import ScenarioError


def test_paper_scenario_states_section_4():
    sc = hfv.load_scenario('paper')
    assert sc['plant'] == 'fuzzy'
    faults = {f['sensor']: f for f in sc['faults']}
    assert faults['V']['kind'] == 'bias' and faults['V']['magnitude'] == 30
    assert faults['h']['omega'] == 1.07 and faults['h']['phase'] == -2.0
    assert sc['disturbance']['D'][4] == pytest.approx(3.141592653589793 / 60)
    assert sc['noise']['gain'] == [0.1, 0.0, 0.3, 0.0, 0.0]
    assert sc['desired'][0] == 100.0 and sc['desired'][2] == 1000.0


def write(tmp_path, text):
    path = tmp_path / 'case.toml'
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, message", [
    ("final_time = 10.0\nseeds = 1\n", "unknown key 'seeds'"),
    ("[noise]\ngain = [0.1, 0, 0.3, 0, 0]\nstdev = 1.0\n",
     "unknown key 'noise.stdev'"),
    ("final_time = 'long'\n", "'final_time' must be a number, got str"),
    ("plant = 'wind tunnel'\n", "'plant' must be one of"),
    ("[[faults]]\nsensor = 'alt'\nkind = 'bias'\nonset = 1.0\n"
     "magnitude = 1.0\n", "'faults\\[0\\].sensor' 'alt' is not a sensor"),
    ("[[faults]]\nsensor = 'V'\nkind = 'bias'\nonset = -1.0\n"
     "magnitude = 1.0\n", "'faults\\[0\\].onset' must be >= 0"),
    ("[[faults]]\nsensor = 'V'\nkind = 'bias'\nonset = 1.0\n",
     "'faults\\[0\\].magnitude' is missing"),
    ("[structure]\nswitch_time = -5.0\n",
     "'structure.switch_time' must be >= 0"),
    ("[disturbance]\nD = [0, 0, 1]\n", "'disturbance.D' must have 5 entries"),
    ("seed = 1.5\n", "'seed' must be a nonnegative integer"),
    ("final_time = 1.0\noutput_step = 2.0\n", "'output_step' must be smaller"),
    ("final_time = = 3\n", "is not valid TOML"),
    ("[command]\ntau = -1.0\n", "'command.tau' must be >= 0"),
    ("[integration]\nrtol = 0\n", "'integration.rtol' must be positive"),
    ("[integration]\nmethod = 'LSODA'\n",
     "'integration.method' must be one of \\['RK45', 'BDF', 'Radau'\\]"),
    ("[integration]\nmethod = 45\n",
     "'integration.method' must be a string"),
    ("[diagnosis]\ndecay = 0.5\nmax_rate = 0.4\n",
     "'diagnosis.max_rate' must exceed"),
    ("[diagnosis]\npi_objective = 'fast'\n",
     "'diagnosis.pi_objective' must be one of"),
    ("[diagnosis]\npi_attenuation = 1.0\n",
     "'diagnosis.pi_attenuation' weighs the PI baseline's bound"),
    ("[diagnosis]\nestimator_decay = 0.5\nmax_rate = 0.4\n",
     "'diagnosis.max_rate' \\(the radius of the PI baseline's modes\\)"),
    ("[model]\ncurvature = -0.1\n", "'model.curvature' must be >= 0"),
    ("[diagnosis]\nstandby = 1\n", "'diagnosis.standby' must be true or false"),
    ("[diagnosis]\nlatency = \"yes\"\n",
     "'diagnosis.latency' must be true or false"),
    ("[diagnosis]\nfault_limit = [1, 1, 1, 1]\n",
     "'diagnosis.fault_limit' must have 5 entries"),
    ("[diagnosis]\nfault_limit = [1, 1, 0, 1, 1]\n",
     "'diagnosis.fault_limit' must be positive"),
    ("[noise]\ngain = [0, 0, 0, 0, 0]\n", "'noise' is zero"),
    ("[diagnosis]\nstate_limit = [1, 1, 1]\n",
     "'diagnosis.state_limit' must have 5 entries"),
    ("[diagnosis]\nstate_limit = [1, -1, 1, 1, 1]\n",
     "'diagnosis.state_limit' must be positive"),
    ("[diagnosis]\ndisturbance_limit = 0.0\n",
     "'diagnosis.disturbance_limit' must be positive"),
    ("[diagnosis]\ndisturbance_limit = [0.2]\n",
     "'diagnosis.disturbance_limit' must be a number, got list"),
    ("[diagnosis]\nhandover = -1.0\n",
     "'diagnosis.handover' must be positive"),
    ("[diagnosis]\nhandover = 2.0\nconsistency = true\n"
     "consistency_fallback = 'hold'\n",
     "'diagnosis.handover' fades a withdrawn set's compensation"),
])
def test_malformed_scenarios_name_the_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioError, match=message):
        hfv.load_scenario(path)


def test_pi_objective_defaults_to_the_disturbance_and_keeps_the_old_form(
        tmp_path):
    assert hfv.load_scenario('paper')['diagnosis']['pi_objective'] == \
        'disturbance'
    sc = hfv.load_scenario(write(tmp_path, "[noise]\ngain = [0.1, 0, 0.3, "
                                 "0, 0]\n[diagnosis]\npi_objective = "
                                 "'gains'\npi_attenuation = 1.0\n"))
    assert sc['diagnosis']['pi_objective'] == 'gains'
    assert sc['diagnosis']['pi_attenuation'] == 1.0


def test_unknown_name_or_missing_file():
    with pytest.raises(ScenarioError, match="neither a shipped scenario"):
        hfv.load_scenario('no-such-case')


def test_command_line_reports_one_line_and_exit_code_2(tmp_path, capsys):
    bad = write(tmp_path, "[[faults]]\nsensor = 'alt'\nkind = 'bias'\n"
                "onset = 1.0\nmagnitude = 1.0\n")
    assert main(['check', str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'faults[0].sensor' 'alt'" in err[0]
    assert main(['check', 'paper']) == 0
    assert 'bias on V from 20 s' in capsys.readouterr().out
    assert main(['check', 'nonlinear']) == 0
    assert 'alpha-curvature saturated at 0.1 rad' in capsys.readouterr().out
    assert main(['frobnicate']) == 2


def test_command_line_as_a_process_has_no_traceback(tmp_path):
    bad = write(tmp_path, "final_time = 'x'\n")
    proc = subprocess.run([sys.executable, '-m', 'ftc', 'check', str(bad)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert proc.stderr.count('\n') == 1


def test_the_estimators_limits_default_to_the_state_envelope(tmp_path):
    # No fault or disturbance limit, and the state limited to 20 times
    # the run's envelope (the commanded change plus each signal's typical
    # size), or twice where the nominal loop flies the plant without
    # faults where that is further: on `paper` the T-S plant's pull-up
    # reaches 0.853 rad of alpha and 1.61 rad/s of q (the fault-free run's
    # time series), beyond the envelope's 0.2.
    sc = hfv.load_scenario('paper')
    assert sc['diagnosis']['fault_limit'] is None
    assert sc['diagnosis']['state_limit'] is None
    assert sc['diagnosis']['disturbance_limit'] is None
    case = hfv.build_case(sc)
    est = case.loops['ftc'].blocks['estimator']
    envelope = hfv.STATE_LIMIT * np.array([200.0, 0.01, 2000.0, 0.01, 0.01])
    limit = est.ftc.sampled['limit']
    np.testing.assert_allclose(limit[:3], envelope[:3])
    np.testing.assert_allclose(limit[3:5], hfv.REACH_MARGIN * np.array(
        [0.853, 1.61]), rtol=0.01)
    assert np.all(np.isinf(limit[5:]))
    sc = hfv.load_scenario(write(tmp_path, "[noise]\ngain = [0.1, 0, 0, "
                                 "0, 0]\n[diagnosis]\nfault_limit = "
                                 "[1, 2, 3, 4, 5]\nstate_limit = "
                                 "[6, 7, 8, 9, 10]\ndisturbance_limit = "
                                 "0.5\n"))
    assert sc['diagnosis']['fault_limit'] == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert sc['diagnosis']['disturbance_limit'] == 0.5
    assert sc['diagnosis']['state_limit'] == [6.0, 7.0, 8.0, 9.0, 10.0]


def test_the_handover_reaches_the_estimator_and_not_the_sampled_run():
    # `diagnosis.handover` is the estimator block's `handover`, off by
    # default (the paper), and the discrete execution refuses it before
    # any work.
    sc = hfv.load_scenario('paper')
    assert sc['diagnosis']['handover'] is None
    est = hfv.build_case(sc).loops['ftc'].blocks['estimator']
    assert est.ftc.sampled['handover'] is None
    sc['diagnosis']['handover'] = 2.0
    blocks = hfv.build_case(sc).loops['ftc'].blocks
    est = blocks['estimator']
    assert est.ftc.sampled['handover'] == 2.0
    assert 'est0_weight' in est.state_labels
    # The FTC controller compensates the handed-over estimates.
    assert {'est_comp_V', 'est_comp_dhat'} <= set(
        blocks['controller'].input_labels)
    assert 'est_xfw_V' not in blocks['controller'].input_labels
    with pytest.raises(ValueError, match="does not run "
                       "'diagnosis.handover'"):
        hfv.run_case(sc, execution='discrete')
