"""The gain study of the noise claim: both controllers with their feedback gains scaled, on the paper's runs.

The paper explains FF+PID's accuracy under noise by the model doing most of the control
action; if so, the feed-forward should let the feedback gains come down, and with them
the noise the feedback passes on, while the model errors stay covered. The study scales
the impedance gains (stiffness, damping, integral gain) of both controllers by each of
:data:`SCALES` on the nominal, noise and robustness scenarios of the paper set and
writes one row per scaling (``gain_study.json``; the figure and the verdict are the
analysis layer's).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping, Sequence

from hurex_mj.analysis.claims import noise_induced_deg
from hurex_mj.analysis.metrics import compute_metrics
from hurex_mj.controllers import FeedbackGains
from hurex_mj.experiments.worker_pool import in_order
from hurex_mj.sim.build import run_scenario
from hurex_mj.sim.scenario import load_scenario

#: Scalings of the feedback gains, x the shared defaults.
SCALES = (0.1, 0.25, 0.5, 1.0)
#: The impedance gains the study scales (the force loops are kept: they close the cable forces).
SCALED_GAINS = ("stiffness", "damping", "integral_gain")
CONTROLLERS = ("pid", "ff_pid")


def scaled_options(scenario: Any, controller: str, scale: float) -> dict[str, Any]:
    """The scenario's options for `controller` with the impedance gains times `scale`."""
    options = scenario.options_for(controller)
    defaults = FeedbackGains()
    for name in SCALED_GAINS:
        options[name] = scale * float(options.get(name, getattr(defaults, name)))
    return options


def run_one(task: tuple[str, str, float, float | None]) -> dict[str, Any]:
    """One scenario x controller at one scaling: its RMSE and air (a worker's entry)."""
    source, controller, scale, duration = task
    scenario = load_scenario(source)
    scenario = dataclasses.replace(scenario, controller_options={
        **scenario.controller_options, controller: scaled_options(scenario, controller, scale)})
    record = compute_metrics(run_scenario(scenario, controller, duration=duration),
                             scenario.plant.supply_pressure_bar)
    return {"scenario": scenario.name, "controller": controller, "scale": scale,
            "rmse_deg": record["rmse_deg"], "air_used_g": record["air_used_g"]}


def run_gain_study(scenarios: Sequence[Any], duration: float | None = None, workers: int = 1,
                   scales: Sequence[float] = SCALES) -> list[dict[str, Any]]:
    """Every run of the study (`scenarios`: the loaded nominal, noise and robustness ones)."""
    tasks = [(str(s.source), c, scale, duration) for scale in scales for s in scenarios for c in CONTROLLERS]
    return in_order(run_one, tasks, workers)


def summarise(runs: Sequence[Mapping[str, Any]], roles: Mapping[str, str | None]) -> list[dict[str, Any]]:
    """One row per scaling: each controller's RMSE under noise, its noise-induced part, its
    worst RMSE under a model error, and its air on the noise run."""
    nominal = next(s for s, r in roles.items() if r == "nominal")
    noise = next(s for s, r in roles.items() if r == "noise")
    robustness = [s for s, r in roles.items() if r == "robustness"]
    by = {(r["scale"], r["scenario"], r["controller"]): r for r in runs}
    rows = []
    for scale in sorted({r["scale"] for r in runs}):
        row: dict[str, Any] = {"scale": scale}
        for c, key in (("pid", "pid"), ("ff_pid", "ff")):
            noisy, clean = by[(scale, noise, c)]["rmse_deg"], by[(scale, nominal, c)]["rmse_deg"]
            row[f"{key}_noise_deg"] = noisy
            row[f"{key}_nominal_deg"] = clean
            row[f"{key}_noise_induced_deg"] = noise_induced_deg(noisy, clean)
            row[f"{key}_robust_max_deg"] = max(by[(scale, s, c)]["rmse_deg"] for s in robustness)
            row[f"{key}_noise_air_g"] = by[(scale, noise, c)]["air_used_g"]
        rows.append(row)
    return rows


__all__ = ["SCALES", "SCALED_GAINS", "scaled_options", "run_gain_study", "summarise"]
