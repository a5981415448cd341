"""The paper's claims (sections 5 and 6) audited against the run records: measurement, comparison, verdict.

Every verdict of a measured claim is computed from the records (and the gain study's,
when it ran), with the thresholds below, so a change of the twin that moves a number
across one changes the verdict; eq 11's is computed from the equation itself. Paper: McDaid et al., HuREx, sections 5 (Figs 6-11) and 6; eq 11.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from hurex_mj.analysis.records import index_runs

#: "Accurate" tracking of the paper's 10 deg sine: an RMSE of at most 5 % of the amplitude, deg.
ACCURATE_DEG = 0.5
#: A "clear" improvement or a "severe" effect: at least this ratio.
CLEAR_RATIO = 2.0
#: "No noticeable performance decrement": a modelling error raises the RMSE by at most this factor.
NOTICEABLE_RATIO = 1.5
#: The robustness target for FF+PID under a +-50 % model error, deg RMSE (:mod:`hurex_mj.analysis.targets`).
ROBUST_DEG = 0.3

#: What each of the paper's figures shows (section 5), by the scenario files' `figure` key.
PAPER_FIGURES = {
    "Figs 6-7": "the 10 deg, 20 s sine tracked by PID (Fig 6) and FF+PID (Fig 7) on the ideal model",
    "Figs 8-9": "the same with noise on the position sensor",
    "Figs 10-11": "the same with the shank mass off by +-50 % (the controllers keep the nominal model)",
}

REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_RUN = "reproduced", "partly reproduced", "not reproduced", "not run"


@dataclass(frozen=True)
class Claim:
    """One claim of the paper, what the twin measured, the comparison it implies and the verdict."""

    claim: str
    figure: str
    measured: str
    comparison: str
    verdict: str
    why: str


def noise_induced_deg(noisy: float, clean: float) -> float:
    """The part of an RMSE the noise adds, deg: sqrt(noisy^2 - clean^2) (independent errors)."""
    return math.sqrt(max(0.0, noisy * noisy - clean * clean))


def _rmse(by: Mapping, scenario: str | None, controller: str) -> float | None:
    value = by.get((scenario, controller), {}).get("rmse_deg") if scenario else None
    return None if value is None else float(value)


def _missing(claim: str, figure: str) -> Claim:
    return Claim(claim, figure, "-", "-", NOT_RUN, "the runs it needs are not in this report")


def accuracy_claim(by: Mapping, nominal: str | None) -> Claim:
    claim, figure = "both controllers track the sine accurately on the ideal model", "Figs 6-7"
    pid, ff = _rmse(by, nominal, "pid"), _rmse(by, nominal, "ff_pid")
    if pid is None or ff is None:
        return _missing(claim, figure)
    accurate = [name for name, value in (("PID", pid), ("FF+PID", ff)) if value <= ACCURATE_DEG]
    verdict = REPRODUCED if len(accurate) == 2 else (PARTLY if accurate else NOT_REPRODUCED)
    return Claim(claim, figure, f"RMSE PID {pid:.3f} deg, FF+PID {ff:.4f} deg",
                 f"each RMSE <= {ACCURATE_DEG:g} deg (5 % of the 10 deg amplitude)", verdict,
                 f"{' and '.join(accurate) or 'neither'} within {ACCURATE_DEG:g} deg on the nominal plant.")


def noise_claim(by: Mapping, nominal: str | None, noise: str | None, study: Sequence[Mapping] = ()) -> Claim:
    claim = ("noise severely affects the closed loop only; with the feed-forward the tracking stays accurate "
             "because the model does most of the control action")
    figure = "Figs 8-9"
    values = {c: (_rmse(by, noise, c), _rmse(by, nominal, c)) for c in ("pid", "ff_pid")}
    if any(v is None for pair in values.values() for v in pair):
        return _missing(claim, figure)
    induced = {c: noise_induced_deg(*values[c]) for c in values}
    ratio = induced["pid"] / induced["ff_pid"] if induced["ff_pid"] > 0 else math.inf
    ff_accurate, ff_better = values["ff_pid"][0] <= ACCURATE_DEG, values["ff_pid"][0] < values["pid"][0]
    pid_severe = values["pid"][0] >= CLEAR_RATIO * values["pid"][1] or values["pid"][0] > ACCURATE_DEG
    if ratio >= CLEAR_RATIO and ff_accurate and pid_severe:
        verdict, why = REPRODUCED, "the noise adds much more error to PID than to FF+PID, and PID suffers."
    elif ff_better:
        verdict = PARTLY
        if ratio >= CLEAR_RATIO:
            why = (f"the noise adds {ratio:.1f}x more error to PID, but PID is not severely affected (RMSE "
                   f"{values['pid'][1]:.3f} -> {values['pid'][0]:.3f} deg).")
        elif ratio >= 1.0 / CLEAR_RATIO:
            why = (f"FF+PID stays better in total, but the noise adds about as much error to both ({ratio:.2f}x): it "
                   "enters through the same feedback, so the feed-forward does not shield the loop from it.")
        else:
            why = f"FF+PID stays better in total, though the noise adds more error to it ({ratio:.2f}x)."
    else:
        verdict, why = NOT_REPRODUCED, "with noise FF+PID is not better than PID."
    why += " " + gain_study_sentence(study)
    return Claim(claim, figure,
                 f"RMSE with 0.5 deg noise PID {values['pid'][0]:.3f} deg, FF+PID {values['ff_pid'][0]:.3f} deg; "
                 f"noise-induced part PID {induced['pid']:.3f} deg, FF+PID {induced['ff_pid']:.3f} deg",
                 f"noise-induced part of PID >= {CLEAR_RATIO:g}x that of FF+PID, and FF+PID <= {ACCURATE_DEG:g} deg",
                 verdict, why.strip())


def robustness_claim(by: Mapping, nominal: str | None, robustness: Sequence[str]) -> Claim:
    claim = "FF+PID stays consistent under +-50 % mass and friction errors: no noticeable performance decrement"
    figure = "Figs 10-11, section 5"
    clean = _rmse(by, nominal, "ff_pid")
    runs = {s: _rmse(by, s, "ff_pid") for s in robustness}
    if clean is None or not runs or any(v is None for v in runs.values()):
        return _missing(claim, figure)
    ratios = {s: v / clean if clean > 0 else math.inf for s, v in runs.items()}
    worst = max(ratios, key=ratios.get)
    within = all(v <= ROBUST_DEG for v in runs.values())
    if all(r <= NOTICEABLE_RATIO for r in ratios.values()):
        verdict, why = REPRODUCED, "no model error raises the RMSE noticeably."
    elif within:
        verdict = PARTLY
        why = (f"every run stays within {ROBUST_DEG:g} deg, but the RMSE rises up to {ratios[worst]:.1f}x the "
               f"nominal one ({worst}): accurate, not undiminished.")
    else:
        verdict, why = NOT_REPRODUCED, f"a model error takes FF+PID beyond {ROBUST_DEG:g} deg ({worst})."
    measured = ", ".join(f"{s} {v:.3f} deg ({ratios[s]:.1f}x)" for s, v in runs.items())
    return Claim(claim, figure, f"FF+PID RMSE {measured}; nominal {clean:.4f} deg",
                 f"each ratio to the nominal run <= {NOTICEABLE_RATIO:g} (and each RMSE <= {ROBUST_DEG:g} deg)",
                 verdict, why)


def speed_claim(by: Mapping, nominal: str | None, chirp: str | None) -> Claim:
    claim, figure = "the feed-forward gives a clear improvement on the speed and accuracy", "section 6"
    pid, ff = _rmse(by, nominal, "pid"), _rmse(by, nominal, "ff_pid")
    lag = {c: by.get((nominal, c), {}).get("phase_lag_s") for c in ("pid", "ff_pid")}
    if pid is None or ff is None or None in lag.values():
        return _missing(claim, figure)
    accuracy = pid / ff if ff > 0 else math.inf
    faster = abs(lag["ff_pid"]) < abs(lag["pid"])
    chirp_text = ""
    cp, cf = _rmse(by, chirp, "pid"), _rmse(by, chirp, "ff_pid")
    if cp is not None and cf is not None:
        chirp_text = f"; chirp 0.05-0.5 Hz RMSE PID {cp:.3f} deg, FF+PID {cf:.3f} deg"
    clear = accuracy >= CLEAR_RATIO
    verdict = REPRODUCED if clear and faster else (PARTLY if clear or faster else NOT_REPRODUCED)
    return Claim(claim, figure,
                 f"nominal sine RMSE PID/FF+PID = {accuracy:.1f}x; phase lag PID {lag['pid']:.4f} s, FF+PID "
                 f"{lag['ff_pid']:.4f} s{chirp_text}",
                 f"accuracy: RMSE ratio >= {CLEAR_RATIO:g}; speed: a smaller phase lag", verdict,
                 f"accuracy {'clearly better' if clear else 'not clearly better'}, lag "
                 f"{'smaller' if faster else 'not smaller'} with the feed-forward.")


def eq11_claim(radius: float = 0.02, mean_force: float = 300.0, torque: float = 1.0) -> Claim:
    """Eq 11 as written, F_di = tau_d / r + F_ni for both cables, evaluated in eq 5's torque (F0 - F1) r."""
    f0 = f1 = torque / radius + mean_force
    delivered = (f0 - f1) * radius
    verdict = REPRODUCED if math.isclose(delivered, torque) else NOT_REPRODUCED
    return Claim("eq 11: cable force references F_di = tau_d / r + F_ni", "eq 11",
                 f"for tau_d = {torque:g} N m it delivers {delivered:g} N m", "delivered torque = tau_d", verdict,
                 "as written the two references are equal and cancel in (F0 - F1) r; the twin's controllers "
                 "split the torque +-tau_d/(2r) about F_n instead.")


def gain_study_sentence(study: Sequence[Mapping]) -> str:
    """Whether, at some scaling of the feedback gains, FF+PID stays accurate under noise where
    PID does not, the noise adding clearly more error to PID, while the robustness target
    holds (the paper's own explanation)."""
    if not study:
        return ""
    holds = [row["scale"] for row in study if row.get("ff_noise_deg") is not None
             and row["ff_noise_deg"] <= ACCURATE_DEG < row["pid_noise_deg"]
             and row["pid_noise_induced_deg"] >= CLEAR_RATIO * row["ff_noise_induced_deg"]
             and row["ff_robust_max_deg"] <= ROBUST_DEG]
    if holds:
        return (f"Gain study: with the feedback gains at {min(holds):g}x, FF+PID stays accurate under noise where PID "
                f"does not, and the +-50 % target holds: the paper's reading needs lower feedback gains.")
    return ("Gain study: at no scaling of the feedback gains tried does FF+PID stay accurate under noise where PID "
            "does not while the +-50 % target holds.")


def audit(records: Sequence[Mapping[str, Any]], roles: Mapping[str, str | None],
          study: Sequence[Mapping] = ()) -> list[Claim]:
    """Every claim, from the records of the paper set (`roles`: scenario -> role tag)."""
    by = index_runs(records)
    nominal = next((s for s, r in roles.items() if r == "nominal"), None)
    noise = next((s for s, r in roles.items() if r == "noise"), None)
    robustness = [s for s, r in roles.items() if r == "robustness"]
    chirp = "chirp" if any(s == "chirp" for s, _ in by) else None
    return [accuracy_claim(by, nominal), noise_claim(by, nominal, noise, study),
            robustness_claim(by, nominal, robustness), speed_claim(by, nominal, chirp), eq11_claim()]


def figure_caption(figure: str, scenario: str, records: Sequence[Mapping[str, Any]]) -> str | None:
    """One line: what the paper's `figure` shows and what the twin's run of `scenario` shows."""
    what = PAPER_FIGURES.get(figure)
    by = index_runs(records)
    pid, ff = _rmse(by, scenario, "pid"), _rmse(by, scenario, "ff_pid")
    if what is None or pid is None or ff is None:
        return None
    return (f"Paper {figure}: {what}. Twin, `{scenario}`: reference and actual knee angle of both controllers over "
            f"the three cycles; RMSE PID {pid:.3f} deg, FF+PID {ff:.4f} deg.")


def claims_table(claims: Sequence[Claim]) -> str:
    lines = ["| claim (paper) | figure | twin measured | comparison | verdict | why |", "|---|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c.claim} | {c.figure} | {c.measured} | {c.comparison} | **{c.verdict}** | {c.why} |")
    return "\n".join(lines)


__all__ = ["Claim", "audit", "claims_table", "figure_caption", "PAPER_FIGURES", "noise_induced_deg", "gain_study_sentence", "ACCURATE_DEG",
           "CLEAR_RATIO", "NOTICEABLE_RATIO", "ROBUST_DEG"]
