"""The virtual PMA test bench: one muscle, quasi-static pressure sweeps under set loads or clamps, noisy sensors.

Protocol (:class:`Protocol`; chosen from what a real bench does, not to match Table 1):

- **isotonic** (the paper's section 3.4: "subjected to different pressure and linear
  forces, and the contractions were measured"): a dead weight hangs on the muscle, the
  regulator steps the pressure 0 -> 6 -> 0 bar; each step settles (quasi-static) before
  pressure, force and length are read. Loads 100-2,000 N in 100 N steps: the device's
  cables carry up to about 1,200 N (20 N m over the 0.02 m pulley plus the co-contraction),
  with margin. Pressure steps of 0.25 bar, a regulator's practical resolution. A reading
  is kept only while the muscle hangs free (0 < contraction < 25 %): on a stop the load
  cell no longer reads the weight.
- **isometric**: the muscle clamped at set contractions (0-25 % in 2.5 % steps), the
  same pressure sweeps, the force read. The hysteresis state does not move at a clamp.

Sensors (1 sigma, Gaussian, seeded ``numpy.random.Generator``):
pressure 0.005 bar (a 0-10 bar transducer of 0.1 % FS accuracy, i.e. +-0.01 bar at ~2 sigma);
force 1 N (a 5 kN load cell of class C3, 0.02 % FS); length 0.05 mm (a 0.1 mm-resolution
linear potentiometer), i.e. 0.017 % of the 300 mm rest length.

The muscle is the physical law (:mod:`hurex_mj.physics.mckibben`, hysteresis states
integrated along the protocol: w follows the contraction, clamped at +-1, exactly as
its rate function integrates) or eq 10 itself (no hysteresis; the fit then recovers eq 10).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hurex_mj.core.fields import Choice, Field, check_declared, declare
from hurex_mj.physics import mckibben
from hurex_mj.physics.mckibben import McKibbenParams
from hurex_mj.physics.muscle_laws import MUSCLE_LAWS, MuscleLaw

#: The bench's default muscle: the physical law (eq 10 on the bench recovers eq 10 itself).
DEFAULT_MUSCLE = "physical"
MODES = ("isotonic", "isometric")


@dataclass(frozen=True)
class Protocol:
    """The bench's protocol and sensor noise (module docstring says why each figure)."""

    mode: str = declare("isotonic", Choice(MODES), "the paper's: set loads, measured contraction")
    load_min_n: float = declare(100.0, Field("N", 0.0, 6000.0, "lightest weight"))
    load_max_n: float = declare(2000.0, Field("N", 0.0, 6000.0, "covers the device's cable forces"))
    load_step_n: float = declare(100.0, Field("N", 1.0, 6000.0, "weight increment"))
    pressure_step_bar: float = declare(0.25, Field("bar", 0.01, 3.0, "regulator step"))
    pressure_noise_bar: float = declare(0.005, Field("bar", 0.0, 1.0, "0.1 % FS of a 10 bar transducer"))
    force_noise_n: float = declare(1.0, Field("N", 0.0, 100.0, "5 kN load cell, class C3"))
    length_noise_mm: float = declare(0.05, Field("mm", 0.0, 10.0, "0.1 mm linear potentiometer"))
    cycles: int = declare(1, Field("", 1, 20, "rising + falling sweeps per load", integer=True))

    def __post_init__(self) -> None:
        check_declared(self, prefix="bench ")

    def pressures_bar(self) -> np.ndarray:
        """One cycle: 0 -> 6 -> 0 bar gauge."""
        up = np.arange(0.0, 6.0 + 1e-9, self.pressure_step_bar)
        return np.concatenate([up, up[-2::-1]])

    def set_points(self) -> np.ndarray:
        """Loads (N, isotonic) or clamp contractions (%, isometric)."""
        if self.mode == "isometric":
            return np.arange(0.0, 25.0 + 1e-9, 2.5)
        return np.arange(self.load_min_n, self.load_max_n + 1e-9, self.load_step_n)


@dataclass
class BenchData:
    """Readings (noisy) and truth of one bench run; `rising` marks the rising half-sweeps."""

    contraction_pct: np.ndarray
    force_n: np.ndarray
    pressure_bar: np.ndarray
    rising: np.ndarray
    set_point: np.ndarray
    truth: dict[str, np.ndarray] = field(default_factory=dict)


class _Muscle:
    """Force of one muscle (a registered law, its states driven as the physical law's hysteresis)
    at contraction ratio eps of the bench's McKibbenParams (rest length, stops, slips)."""

    def __init__(self, law: MuscleLaw, params: McKibbenParams) -> None:
        self.law, self.p = law, params
        self.law_params = params if law.params_type is McKibbenParams else law.default_params()
        self.w = np.zeros(mckibben.ELEMENTS)

    def states_at(self, eps: float, eps_before: float) -> np.ndarray:
        """w after the contraction moved from eps_before to eps (the play operator, exact)."""
        return np.clip(self.w + (eps - eps_before) / np.array(self.p.slips), -1.0, 1.0)

    def force(self, eps: float, p_bar: float, w: np.ndarray) -> float:
        return self.law.force_at_ratio(self.law_params, eps, self.p.rest_length, p_bar, tuple(w[:self.law.states]))


def _solve_isotonic(muscle: _Muscle, load: float, p_bar: float, eps_before: float) -> float:
    """Contraction ratio where the muscle holds `load` N at `p_bar` (bisection; the force falls
    with eps, hysteresis included); clipped to the stops 0 and max_ratio."""
    top = muscle.p.max_ratio

    def excess(eps: float) -> float:
        return muscle.force(eps, p_bar, muscle.states_at(eps, eps_before)) - load

    if excess(0.0) <= 0.0:
        return 0.0
    if excess(top) >= 0.0:
        return top
    low, high = 0.0, top
    for _ in range(50):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if excess(mid) > 0.0 else (low, mid)
    return 0.5 * (low + high)


def run_bench(protocol: Protocol | None = None, muscle: str = DEFAULT_MUSCLE, params: McKibbenParams | None = None,
              seed: int = 0) -> BenchData:
    """Run the protocol on one registered muscle law; returns the kept readings with sensor noise (seeded)."""
    protocol = protocol or Protocol()
    if muscle not in MUSCLE_LAWS:
        raise ValueError(f"muscle = {muscle!r}; allowed: {', '.join(MUSCLE_LAWS)}")
    law = MUSCLE_LAWS[muscle]
    params = params or McKibbenParams()
    rng = np.random.default_rng(seed)
    sweep = protocol.pressures_bar()
    rising_half = np.concatenate([np.ones(sweep.size // 2 + 1, bool), np.zeros(sweep.size // 2, bool)])
    rows: list[tuple[float, float, float, bool, float]] = []
    for point in protocol.set_points():
        m = _Muscle(law, params)
        eps = point / 100.0 if protocol.mode == "isometric" else 0.0
        for _ in range(protocol.cycles):
            for p_bar, rising in zip(sweep, rising_half):
                if protocol.mode == "isometric":
                    f = m.force(eps, p_bar, m.w)
                    if f > 0.0:
                        rows.append((eps, f, p_bar, rising, point))
                    continue
                new = _solve_isotonic(m, point, p_bar, eps)
                m.w, eps = m.states_at(new, eps), new
                if 0.0 < eps < params.max_ratio:
                    rows.append((eps, point, p_bar, rising, point))
    if not rows:
        raise ValueError("the protocol produced no reading inside the muscle's range")
    eps, f, p, rising, sets = (np.array(col) for col in zip(*rows))
    c = 100.0 * eps
    length_noise_pct = protocol.length_noise_mm * 1e-3 / params.rest_length * 100.0
    return BenchData(contraction_pct=c + rng.normal(0.0, length_noise_pct, c.size),
                     force_n=f + rng.normal(0.0, protocol.force_noise_n, c.size),
                     pressure_bar=p + rng.normal(0.0, protocol.pressure_noise_bar, c.size),
                     rising=rising.astype(bool), set_point=sets,
                     truth={"contraction_pct": c, "force_n": f, "pressure_bar": p})
