"""The paper's claims are judged from the records: change a record, the verdict follows."""

from __future__ import annotations

import math

import pytest

from hurex_mj.analysis import claims

ROLES = {"nominal_sine": "nominal", "sine_position_noise": "noise", "shank_mass_plus50": "robustness",
         "friction_minus50": "robustness"}


def records(**changes: float) -> list[dict]:
    """Records shaped like the paper set's, RMSE and phase lag per (scenario, controller);
    `changes` as scenario__controller=rmse."""
    rmse = {("nominal_sine", "pid"): 0.211, ("nominal_sine", "ff_pid"): 0.0105,
            ("sine_position_noise", "pid"): 0.236, ("sine_position_noise", "ff_pid"): 0.089,
            ("shank_mass_plus50", "pid"): 0.30, ("shank_mass_plus50", "ff_pid"): 0.096,
            ("friction_minus50", "pid"): 0.19, ("friction_minus50", "ff_pid"): 0.049}
    for key, value in changes.items():
        scenario, controller = key.split("__")
        rmse[(scenario, controller)] = value
    return [{"scenario": s, "controller": c, "rmse_deg": v, "phase_lag_s": 0.09 if c == "pid" else 0.0}
            for (s, c), v in rmse.items()]


def verdicts(recs, study=()) -> dict[str, str]:
    return {c.figure: c.verdict for c in claims.audit(recs, ROLES, study)}


def test_the_measured_verdicts():
    v = verdicts(records())
    assert v == {"Figs 6-7": claims.REPRODUCED, "Figs 8-9": claims.PARTLY, "Figs 10-11, section 5": claims.PARTLY,
                 "section 6": claims.REPRODUCED, "eq 11": claims.NOT_REPRODUCED}


def test_the_noise_verdict_follows_the_noise_induced_error():
    # PID's noise-induced part sqrt(0.5^2 - 0.211^2) = 0.45 deg, > 2 x FF+PID's 0.088: the paper's claim
    assert verdicts(records(sine_position_noise__pid=0.5))["Figs 8-9"] == claims.REPRODUCED
    assert verdicts(records(sine_position_noise__ff_pid=0.3))["Figs 8-9"] == claims.NOT_REPRODUCED
    # a quiet FF+PID alone is not the claim: PID must suffer too
    assert verdicts(records(sine_position_noise__ff_pid=0.011))["Figs 8-9"] == claims.PARTLY


def test_the_robustness_verdict_follows_the_ratio_to_the_nominal_run():
    small = records(shank_mass_plus50__ff_pid=0.012, friction_minus50__ff_pid=0.011)
    assert verdicts(small)["Figs 10-11, section 5"] == claims.REPRODUCED
    assert verdicts(records(friction_minus50__ff_pid=0.31))["Figs 10-11, section 5"] == claims.NOT_REPRODUCED


def test_the_accuracy_and_speed_verdicts_follow_the_records():
    assert verdicts(records(nominal_sine__pid=0.6))["Figs 6-7"] == claims.PARTLY
    assert verdicts(records(nominal_sine__pid=0.015))["section 6"] == claims.PARTLY  # faster, not clearly more accurate


def test_missing_runs_are_not_judged():
    assert verdicts([r for r in records() if r["scenario"] != "sine_position_noise"])["Figs 8-9"] == claims.NOT_RUN


def test_eq11_as_written_delivers_no_torque():
    claim = claims.eq11_claim(radius=0.02, mean_force=300.0, torque=5.0)
    assert claim.verdict == claims.NOT_REPRODUCED and "0 N m" in claim.measured


def test_noise_induced_part_is_the_root_of_the_difference_of_squares():
    assert claims.noise_induced_deg(0.5, 0.3) == pytest.approx(0.4)
    assert claims.noise_induced_deg(0.2, 0.3) == 0.0
    assert math.isclose(claims.noise_induced_deg(0.236, 0.211), 0.1057, rel_tol=1e-3)


def test_the_gain_study_sentence_finds_a_scaling_where_the_papers_reading_holds():
    row = {"scale": 0.25, "ff_noise_deg": 0.06, "pid_noise_deg": 0.86, "ff_robust_max_deg": 0.29,
           "pid_noise_induced_deg": 0.4, "ff_noise_induced_deg": 0.05}
    assert "0.25x" in claims.gain_study_sentence([row])
    assert "at no scaling" in claims.gain_study_sentence([{**row, "ff_robust_max_deg": 0.40}])
    # PID off under noise only because it is off without noise: not the paper's reading
    assert "at no scaling" in claims.gain_study_sentence([{**row, "pid_noise_induced_deg": 0.06}])
