"""Physics of the KneeTwin against independent computations written in this file.

Every reference here is built from the paper's equations typed into the test (eqs 1-10,
14 and the exact hip-knee equation derived below), integrated with scipy, solved with
brentq, or a conservation law; none is the twin's own output.

Exact knee equation with a moving hip (derived for these tests). Hip at the origin, the
knee at l_t (-sin th, -cos th) in the sagittal (x, z) plane, shank a uniform rod of mass m,
length L, centre of mass at c = L/2 from the knee, absolute angle phi = th + tk:
    T = 1/2 m l_t^2 th'^2 + 1/2 J phi'^2 + m l_t c th' phi' cos(tk),   J = m c^2 + I_c = m L^2/3
    V = -m g (l_t cos th + c cos phi)
Lagrange for tk:
    J (th'' + tk'') + m c l_t (th'' cos tk + th'^2 sin tk) + B tk' + G sin(th + tk) = tau,
with G = m g c = L m g/2 (eq 4). With the hip fixed (th = const) this is eq 1.
"""

import math
import time

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import hurex_mj
from hurex_mj.tasks.trajectories import Constant, Sine

# ---------------------------------------------------------------- the paper, re-typed
#: The physics must not depend on the callback backend: every test runs on both.
pytestmark = pytest.mark.usefixtures("twin_backend")


P00, P10, P01, P20, P11, P30, P21 = 0.025, 0.2181, 0.001016, -0.01748, -4.796e-05, 0.000533, 7.474e-06
A0, A1, A2, A3 = 0.0635, 0.035, 0.0059, 0.000377
GAMMA, RGAS, TEMP, CF, CR = 1.4, 287.0, 293.15, 0.72, 0.528
XI, RP = 0.015, 0.02
P_ATM = 101325.0
P_SUPPLY = 6.0e5 + P_ATM
A_MAX = 2e-6
M, L, B, GRAV, L_THIGH = 4.0, 0.45, 10.0, 9.81, 0.42
J = M * L**2 / 3.0
G = L * M * GRAV / 2.0
RT = RGAS * TEMP
K_CHOKED = math.sqrt(GAMMA / RT * (2.0 / (GAMMA + 1.0)) ** ((GAMMA + 1.0) / (GAMMA - 1.0)))
K_UNCHOKED = math.sqrt(2.0 * GAMMA / (RT * (GAMMA - 1.0)))


def contraction(theta):
    """Eq 14: (flexor, extensor) contraction in m."""
    return XI + RP * (theta + math.pi / 4), XI + RP * (math.pi / 4 - theta)


def volume(x):
    return A0 * x**3 + A1 * x**2 + A2 * x + A3


def dvolume(x):
    return 3 * A0 * x**2 + 2 * A1 * x + A2


def force(x_m, p_abs):
    """Eq 10 solved for F (it is linear in F), slack (0) below the zero-force pressure."""
    c = x_m / 0.3 * 100.0
    p_bar = (p_abs - P_ATM) / 1e5
    f = (p_bar - (P00 + P10 * c + P20 * c**2 + P30 * c**3)) / (P01 + P11 * c + P21 * c**2)
    return max(f, 0.0)


def flow(area, p_up, p_down):
    """Eq 7 signed: positive from p_up to p_down."""
    if area == 0.0 or p_up == p_down:
        return 0.0
    sign = 1.0
    if p_down > p_up:
        p_up, p_down, sign = p_down, p_up, -1.0
    s = p_down / p_up
    if s <= CR:
        lam = K_CHOKED * CF * p_up
    else:
        lam = K_UNCHOKED * math.sqrt(1.0 - s ** ((GAMMA - 1.0) / GAMMA)) * s ** (1.0 / GAMMA) * CF * p_up
    return sign * area * lam


def net_inflow(u, p):
    if u > 0:
        return flow(u * A_MAX, P_SUPPLY, p)
    if u < 0:
        return -flow(-u * A_MAX, p, P_ATM)
    return 0.0


def reduced_rhs(duties, hip=None):
    """Eqs 1 (or the exact moving-hip equation), 7-10, 14. State: tk, tk', P0, P1 (Pa abs)."""
    u0, u1 = duties

    def rhs(t, y):
        th_k, om, p0, p1 = y
        x0, x1 = contraction(th_k)
        tau = (force(x0, p0) - force(x1, p1)) * RP
        if hip is None:
            acc = (tau - B * om - G * math.sin(th_k)) / J
        else:
            th, thd, thdd = hip(t)
            acc = (tau - B * om - G * math.sin(th + th_k) - J * thdd
                   - M * (L / 2) * L_THIGH * (thdd * math.cos(th_k) + thd**2 * math.sin(th_k))) / J
        v0, v1 = volume(x0), volume(x1)
        vd0, vd1 = dvolume(x0) * RP * om, -dvolume(x1) * RP * om
        pd0 = (GAMMA * RT * net_inflow(u0, p0) - GAMMA * p0 * vd0) / v0
        pd1 = (GAMMA * RT * net_inflow(u1, p1) - GAMMA * p1 * vd1) / v1
        return [om, acc, pd0, pd1]

    return rhs


def integrate_reduced(y0, segments, sample_dt, hip=None):
    """Integrate piecewise-constant duties [(duration, (u0, u1)), ...]; sample every sample_dt."""
    y = np.asarray(y0, float)
    t0 = 0.0
    out_t, out_y = [], []
    for duration, duties in segments:
        n = int(round(duration / sample_dt))
        t_eval = t0 + sample_dt * np.arange(1, n + 1)
        sol = solve_ivp(reduced_rhs(duties, hip), (t0, t0 + duration), y, method="DOP853",
                        t_eval=t_eval, rtol=1e-8, atol=[1e-10, 1e-9, 1e-4, 1e-4])
        assert sol.success, sol.message
        out_t.append(sol.t)
        out_y.append(sol.y.T)
        y = sol.y[:, -1]
        t0 += duration
    return np.concatenate(out_t), np.concatenate(out_y)


def run_twin(twin, segments, sample_dt, knee0=0.0, pressures_bar=(2.0, 2.0)):
    twin.reset(knee=knee0, pressures_bar=pressures_bar)
    ts, log = [], []
    with twin.callbacks():
        for duration, duties in segments:
            for _ in range(int(round(duration / sample_dt))):
                twin.step(duties, duration=sample_dt)
                ts.append(twin.time)
                log.append([twin.knee, twin.knee_velocity, *twin.pressures_pa])
    return np.array(ts), np.array(log)


# Open-loop duty sequence: 0.5 s segments over 3 s; the knee stays within about -2..23 deg.
SEGMENTS = [(0.5, (0.5, -0.3)), (0.5, (0.0, 0.0)), (0.5, (-0.4, 0.6)),
            (0.5, (0.8, -0.6)), (0.5, (-0.2, -0.5)), (0.5, (0.3, 0.4))]


@pytest.fixture(scope="module")
def nominal_twin():
    return hurex_mj.KneeTwin()


@pytest.fixture(scope="module")
def open_loop_twin_log(nominal_twin):
    return run_twin(nominal_twin, SEGMENTS, 0.01)


# ---------------------------------------------------------------- static equilibrium
@pytest.mark.parametrize("hip_angle", [0.0, 0.4])
def test_static_equilibrium_closed_valves(hip_angle, record_property):
    """Equal pressures set at theta = 0.3 rad, valves closed, hip held at `hip_angle`.

    With the valves closed eq 8 is dP/P = -gamma dV/V, so each PMA follows the adiabat
    P V^gamma = P_start V_start^gamma. The knee settles where r (F0 - F1) = G sin(theta),
    with F from eq 10 at those pressures: solved independently with brentq.
    """
    theta0, p_bar = 0.3, 3.0
    p_start = p_bar * 1e5 + P_ATM
    v_start = [volume(x) for x in contraction(theta0)]

    def pressures(theta):
        return [p_start * (vs / volume(x)) ** GAMMA for vs, x in zip(v_start, contraction(theta))]

    def residual(theta):
        (x0, x1), (p0, p1) = contraction(theta), pressures(theta)
        return RP * (force(x0, p0) - force(x1, p1)) - G * math.sin(theta + hip_angle)

    theta_eq = brentq(residual, -1.0, 1.0, xtol=1e-14)
    assert abs(theta_eq) > 0.01 and abs(theta_eq - theta0) > 0.05   # pressures changed on the way

    twin = hurex_mj.KneeTwin(hip=Constant(hip_angle)) if hip_angle else hurex_mj.KneeTwin()
    twin.reset(knee=theta0, pressures_bar=(p_bar, p_bar))
    with twin.callbacks():
        twin.step((0.0, 0.0), duration=3.0)
    err = abs(twin.knee - theta_eq)
    p_err = np.max(np.abs(twin.pressures_pa - pressures(theta_eq)) / pressures(theta_eq))
    print(f"\nstatic equilibrium (hip {hip_angle} rad): brentq {theta_eq:.6f} rad, twin {twin.knee:.6f} rad, "
          f"error {math.degrees(err):.2e} deg; pressure error {100 * p_err:.3e} %")
    record_property(f"static_eq_error_deg_hip{hip_angle}", math.degrees(err))
    assert abs(twin.knee_velocity) < 1e-6
    assert math.degrees(err) < 0.02
    assert p_err < 1e-3
    # the pneumatic torque balances gravity in the twin as well (from its own cable forces)
    f0, f1 = twin.cable_forces
    assert RP * (f0 - f1) == pytest.approx(G * math.sin(twin.knee + twin.hip), rel=1e-3)
    assert twin.hip == pytest.approx(hip_angle, abs=1e-6)


# ---------------------------------------------------------------- open loop, hip fixed
def test_open_loop_matches_reduced_model(open_loop_twin_log, record_property):
    """Knee and pressures under a valve-duty sequence match scipy (DOP853, rtol 1e-8) of
    eqs 1, 7-10, 14 over 3 s, within 0.2 deg and 1 %."""
    t_twin, twin_log = open_loop_twin_log
    t0 = time.perf_counter()
    t_ref, ref = integrate_reduced([0.0, 0.0, 2e5 + P_ATM, 2e5 + P_ATM], SEGMENTS, 0.01)
    elapsed = time.perf_counter() - t0
    np.testing.assert_allclose(t_twin, t_ref, atol=1e-9)
    assert np.max(np.abs(ref[:, 0])) < 1.4          # the joint limit is never reached
    assert np.ptp(ref[:, 0]) > 0.3                  # and the knee really moves
    knee_err = np.degrees(np.max(np.abs(twin_log[:, 0] - ref[:, 0])))
    p_err = 100 * np.max(np.abs(twin_log[:, 2:] - ref[:, 2:]) / ref[:, 2:])
    print(f"\nopen loop (3 s): max knee error {knee_err:.4f} deg, max pressure error {p_err:.4f} % "
          f"(knee range {np.degrees(ref[:, 0].min()):.1f}..{np.degrees(ref[:, 0].max()):.1f} deg, "
          f"scipy {elapsed:.2f} s)")
    record_property("open_loop_knee_err_deg", knee_err)
    record_property("open_loop_pressure_err_pct", p_err)
    assert knee_err < 0.2
    assert p_err < 1.0


def test_timestep_convergence(open_loop_twin_log, record_property):
    """Halving the timestep (1 ms -> 0.5 ms) changes the 3 s open-loop run by < 0.05 deg
    and < 0.5 % in pressure."""
    t1, log1 = open_loop_twin_log
    t2, log2 = run_twin(hurex_mj.KneeTwin(timestep=0.0005), SEGMENTS, 0.01)
    np.testing.assert_allclose(t1, t2, atol=1e-9)
    knee_diff = np.degrees(np.max(np.abs(log1[:, 0] - log2[:, 0])))
    p_diff = 100 * np.max(np.abs(log1[:, 2:] - log2[:, 2:]) / log2[:, 2:])
    print(f"\ntimestep 1 ms vs 0.5 ms: max knee change {knee_diff:.4f} deg, "
          f"max pressure change {p_diff:.4f} %")
    record_property("dt_knee_change_deg", knee_diff)
    record_property("dt_pressure_change_pct", p_diff)
    assert knee_diff < 0.05
    assert p_diff < 0.5


# ---------------------------------------------------------------- energy balance of eq 8
def test_eq8_energy_balance(nominal_twin, record_property):
    """gamma R T (m_in - m_out) = Delta(P V) + (gamma - 1) * integral(P dV), per PMA, within 0.5 %.

    Why not mass conservation in the form (m_in - m_out) = Delta(P V / (R T)): eq 8 is the
    adiabatic energy balance of the chamber (inflowing enthalpy gamma R T m-dot / (gamma-1)
    = change of internal energy P V / (gamma-1) + work P dV), with the gas temperature T
    held fixed only in the flow terms. Integrating it gives exactly the law above; the
    isothermal mass balance would need gamma = 1. Physically, air filling or compressed in
    the PMA heats up, so P V/(R T) with T = 293.15 K is not the mass inside. The test also
    prints how far the isothermal form is off, to show it is not a tolerance question.

    Volume from the knee angle through eqs 14 and 9 written here; P dV by the trapezoid rule
    at every physics step; m_in, m_out from the twin's per-PMA air counters.
    """
    twin = nominal_twin
    twin.reset(knee=0.0, pressures_bar=(1.0, 1.2))
    segments = [(0.4, (0.7, -0.5)), (0.4, (0.0, 0.0)), (0.4, (-0.6, 0.9)), (0.4, (0.9, 0.6))]
    p_log, v_log, knee = [twin.pressures_pa.copy()], [[volume(x) for x in contraction(twin.knee)]], [twin.knee]
    dt = twin.params.timestep
    with twin.callbacks():
        for duration, duties in segments:
            for _ in range(int(round(duration / dt))):
                twin.step(duties, duration=dt)
                p_log.append(twin.pressures_pa.copy())
                v_log.append([volume(x) for x in contraction(twin.knee)])
                knee.append(twin.knee)
    p_log, v_log = np.array(p_log), np.array(v_log)
    assert np.ptp(knee) > 0.2                                   # the knee moves: P dV matters
    dv = np.diff(v_log, axis=0)
    p_dv = np.sum(0.5 * (p_log[1:] + p_log[:-1]) * dv, axis=0)
    d_pv = p_log[-1] * v_log[-1] - p_log[0] * v_log[0]
    m_net = twin.air_used_per_pma - twin.air_exhausted_per_pma
    lhs = GAMMA * RT * m_net
    rhs = d_pv + (GAMMA - 1.0) * p_dv
    rel = np.abs(lhs - rhs) / np.abs(lhs)
    iso = np.abs(m_net - d_pv / RT) / np.abs(m_net)            # the isothermal "mass" form
    print(f"\neq 8 energy balance: relative error {100 * rel[0]:.4f} % (flexor), "
          f"{100 * rel[1]:.4f} % (extensor); (gamma-1) int P dV / lhs = "
          f"{(GAMMA - 1) * p_dv[0] / lhs[0]:+.3f}, {(GAMMA - 1) * p_dv[1] / lhs[1]:+.3f}; "
          f"isothermal mass form off by {100 * iso[0]:.1f} %, {100 * iso[1]:.1f} %")
    record_property("energy_balance_err_pct", float(100 * rel.max()))
    assert np.all(np.abs(m_net) * RT > 0.2 * np.abs(p_log[0] * v_log[0]))   # a well-conditioned lhs
    assert np.all(twin.air_used_per_pma > 0) and np.all(twin.air_exhausted_per_pma > 0)
    assert np.all(rel < 0.005)


# ---------------------------------------------------------------- long random runs
def _random_run(duty_source, seconds=20.0):
    """Hold each duty pair for 10 ms; check every 1 ms physics step. Returns the extremes."""
    twin = hurex_mj.KneeTwin()
    twin.reset()
    dt = twin.params.timestep
    n_hold = int(round(0.01 / dt))
    ext = dict(p_min=np.inf, p_max=-np.inf, c_min=np.inf, c_max=-np.inf, f_min=np.inf,
               knee_min=np.inf, knee_max=-np.inf)
    with twin.callbacks():
        for k in range(int(round(seconds / 0.01))):
            duties = duty_source(k)
            for _ in range(n_hold):
                twin.step(duties, duration=dt)
                p, c, f = twin.pressures_pa, twin.contractions, twin.cable_forces
                state = np.concatenate([p, c, f, [twin.knee, twin.knee_velocity, twin.hip]])
                assert np.all(np.isfinite(state)), f"non-finite state at t = {twin.time}"
                ext["p_min"], ext["p_max"] = min(ext["p_min"], p.min()), max(ext["p_max"], p.max())
                ext["c_min"], ext["c_max"] = min(ext["c_min"], c.min()), max(ext["c_max"], c.max())
                ext["f_min"] = min(ext["f_min"], f.min())
                ext["knee_min"], ext["knee_max"] = min(ext["knee_min"], twin.knee), max(ext["knee_max"], twin.knee)
    ext["warnings"] = sum(int(w.number) for w in twin.data.warning)
    ext["time"] = twin.time
    return ext


def _report(label, ext, record_property):
    print(f"\n{label}: pressure {ext['p_min']:.1f}..{ext['p_max']:.1f} Pa abs "
          f"({(ext['p_min'] - P_ATM) / 1e5:+.5f}..{(ext['p_max'] - P_ATM) / 1e5:+.5f} bar gauge), "
          f"contraction {100 * ext['c_min'] / 0.3:.2f}..{100 * ext['c_max'] / 0.3:.2f} %, "
          f"min cable force {ext['f_min']:.3g} N, knee {ext['knee_min']:.3f}..{ext['knee_max']:.3f} rad, "
          f"MuJoCo warnings {ext['warnings']}")
    record_property(f"{label}_p_min_pa", float(ext["p_min"]))
    record_property(f"{label}_p_max_pa", float(ext["p_max"]))


def _assert_physical(ext):
    assert ext["time"] == pytest.approx(20.0, abs=1e-6)
    assert ext["p_min"] >= P_ATM - 100.0          # "tiny": 100 Pa below atmosphere
    assert ext["p_max"] <= P_SUPPLY + 5000.0
    assert ext["f_min"] >= 0.0
    assert ext["c_min"] >= 0.0 and ext["c_max"] <= 0.25 * 0.3
    assert ext["warnings"] == 0


def test_random_duties_stay_physical(record_property):
    """20 s of independent uniform duties in [-1, 1], new every 10 ms (seeded)."""
    rng = np.random.default_rng(20240601)
    table = rng.uniform(-1.0, 1.0, (2000, 2))
    ext = _random_run(lambda k: tuple(table[k]))
    _report("random_uniform", ext, record_property)
    _assert_physical(ext)


def test_random_exhaust_biased_duties_stay_physical(record_property):
    """20 s of random duties around a random per-PMA bias changed every second (seeded), biased
    to the exhaust side and with whole seconds of closed valves (duty exactly 0), so that PMAs
    are vented to atmosphere and then closed while the knee moves. (Uniform duties alone
    keep both PMAs at 2-5 bar and the knee within +-0.12 rad.)

    A closed PMA that expands goes below atmosphere by adiabatic expansion (eq 8 with
    m-dot = 0: P V^gamma = const); that is physics, not an error. The lower bound checked is
    therefore the adiabat from atmosphere over the largest volume ratio the knee range allows,
    P_atm (V(c_min) / V(c_max))^gamma with c over the +-1.5 rad joint range (eq 14).
    """
    rng = np.random.default_rng(99)
    bias = rng.choice([-1.0, -0.6, -0.3, 0.0, 0.3], size=(20, 2))
    closed = rng.random((20, 2)) < 0.35
    table = np.clip(np.repeat(bias, 100, axis=0) + rng.uniform(-0.4, 0.4, (2000, 2)), -1.0, 1.0)
    table[np.repeat(closed, 100, axis=0)] = 0.0
    ext = _random_run(lambda k: tuple(table[k]))
    _report("random_exhaust_biased", ext, record_property)
    c_lo, c_hi = contraction(-1.5)[0], contraction(1.5)[0]
    p_floor = P_ATM * (volume(c_lo) / volume(c_hi)) ** GAMMA
    print(f"adiabatic floor {p_floor:.0f} Pa abs; below atmosphere by {max(P_ATM - ext['p_min'], 0.0):.0f} Pa")
    assert ext["time"] == pytest.approx(20.0, abs=1e-6)
    assert ext["p_min"] >= p_floor
    assert ext["p_max"] <= P_SUPPLY + 5000.0
    assert ext["f_min"] >= 0.0
    assert ext["c_min"] >= 0.0 and ext["c_max"] <= 0.25 * 0.3
    assert ext["warnings"] == 0


def test_closed_pma_expands_below_atmosphere(nominal_twin, record_property):
    """Both PMAs vented (0 bar gauge) at theta = -0.5 rad, valves closed: the cables are slack
    and the shank falls back towards theta = 0 under gravity alone (eq 1 with tau = 0, an
    overdamped pendulum, slow pole ~0.9 /s). The flexor expands and the extensor is
    compressed, each along its adiabat P V^gamma = P_atm V_start^gamma (eq 8 with m-dot = 0):
    the flexor goes about 0.17 bar below atmosphere. Physical, and not flagged."""
    twin = nominal_twin
    theta0 = -0.5
    twin.reset(knee=theta0, pressures_bar=(0.0, 0.0))
    log, forces = [], []
    with twin.callbacks():
        for _ in range(300):
            twin.step((0.0, 0.0), duration=0.01)
            forces.append(twin.cable_forces.copy())
            log.append([twin.knee, *twin.pressures_pa])
    log = np.array(log)
    assert np.all(np.array(forces) == 0.0)
    sol = solve_ivp(lambda t, y: [y[1], (-B * y[1] - G * math.sin(y[0])) / J], (0.0, 3.0), [theta0, 0.0],
                    method="DOP853", t_eval=0.01 * np.arange(1, 301), rtol=1e-10, atol=1e-12)
    knee_err = np.degrees(np.max(np.abs(log[:, 0] - sol.y[0])))
    expected = np.array([[P_ATM * (volume(xs) / volume(xe)) ** GAMMA
                          for xs, xe in zip(contraction(theta0), contraction(th))] for th in sol.y[0]])
    p_err = np.max(np.abs(log[:, 1:] - expected) / expected)
    print(f"\nclosed PMA expansion: flexor min {log[:, 1].min():.0f} Pa abs (adiabat {expected[:, 0].min():.0f}), "
          f"extensor max {log[:, 2].max():.0f} Pa abs (adiabat {expected[:, 1].max():.0f}); "
          f"knee error {knee_err:.4f} deg, pressure error {100 * p_err:.4f} %")
    record_property("closed_expansion_p_min_pa", float(log[:, 1].min()))
    assert knee_err < 0.1
    assert p_err < 1e-3
    assert log[:, 1].min() < P_ATM - 10000.0


# ---------------------------------------------------------------- compression above the supply
# Release from theta = 1.2 rad with both PMAs at the supply and both inlets fully open: the
# extensor (2 % contraction) out-pulls the flexor (18 %), the knee extends at up to 6 rad/s and
# compresses the flexor faster than its 2e-6 m^2 inlet can return air to the supply (eq 7
# back-flow): by eqs 7-8 the flexor pressure peaks about 1.5 bar above the supply.
RELEASE_THETA0, RELEASE_SECONDS = 1.2, 1.0


def test_compression_above_supply_follows_model(nominal_twin, record_property):
    """Stepped with raw mj_step inside twin.callbacks() (the twin's own state checks bypassed):
    the twin's physics matches scipy of the reduced model, including the over-pressure."""
    twin = nominal_twin
    twin.reset(knee=RELEASE_THETA0, pressures_bar=(6.0, 6.0))
    for a in twin.indices.pma_actuators:
        twin.data.ctrl[a] = 1.0
    log = []
    with twin.callbacks():
        for _ in range(int(round(RELEASE_SECONDS / 0.01))):
            mujoco.mj_step(twin.model, twin.data, nstep=10)
            log.append([twin.knee, twin.knee_velocity, *twin.pressures_pa])
    log = np.array(log)
    _, ref = integrate_reduced([RELEASE_THETA0, 0.0, P_SUPPLY, P_SUPPLY], [(RELEASE_SECONDS, (1.0, 1.0))], 0.01)
    knee_err = np.degrees(np.max(np.abs(log[:, 0] - ref[:, 0])))
    p_err = 100 * np.max(np.abs(log[:, 2:] - ref[:, 2:]) / ref[:, 2:])
    print(f"\nrelease from 1.2 rad at supply: flexor peak {(log[:, 2].max() - P_SUPPLY) / 1e5:+.3f} bar over "
          f"supply (scipy {(ref[:, 2].max() - P_SUPPLY) / 1e5:+.3f}); max knee error {knee_err:.3f} deg, "
          f"pressure error {p_err:.3f} %")
    record_property("release_overpressure_bar", float((log[:, 2].max() - P_SUPPLY) / 1e5))
    assert ref[:, 2].max() > P_SUPPLY + 1e5          # the independent model: > 1 bar over supply
    assert knee_err < 0.2
    assert p_err < 1.0


def test_compression_above_supply_is_not_flagged_impossible(nominal_twin):
    """The same release through twin.step must not raise PhysicallyImpossibleState: a PMA
    compressed faster than its inlet orifice can vent back to the supply is above the supply
    pressure by eqs 7-8, which is physics (and a real over-pressure hazard to report), not an
    impossible state."""
    twin = nominal_twin
    twin.reset(knee=RELEASE_THETA0, pressures_bar=(6.0, 6.0))
    with twin.callbacks():
        for _ in range(int(round(RELEASE_SECONDS / 0.01))):
            twin.step((1.0, 1.0), duration=0.01)


# ---------------------------------------------------------------- determinism
def test_determinism_same_seed_bit_identical():
    spec = hurex_mj.SensorSpec.realistic()
    rng = np.random.default_rng(7)
    duties = rng.uniform(-1, 1, (150, 2))

    def log(seed):
        twin = hurex_mj.KneeTwin(sensors=spec, seed=seed)
        twin.reset(knee=0.1, pressures_bar=(2.5, 1.5))
        rows = []
        with twin.callbacks():
            for u in duties:
                twin.step(tuple(u), duration=0.01)
                m = twin.measure()
                rows.append([m.time, m.knee, m.knee_velocity, m.hip, *m.cable_forces, *m.pressures_bar,
                             twin.knee, *twin.pressures_pa, twin.air_used])
        return np.array(rows)

    a, b, c = log(11), log(11), log(12)
    assert np.array_equal(a, b)
    truth = slice(9, None)
    assert np.array_equal(a[:, truth], c[:, truth])      # the physics does not depend on the seed
    assert not np.array_equal(a[:, :9], c[:, :9])        # the measurement noise does
    assert np.any(a[:, 2] != c[:, 2]) and np.any(a[:, 4] != c[:, 4])


# ---------------------------------------------------------------- hip input
def test_hip_follows_sine(record_property):
    """The prescribed hip input 0.3 sin(2 pi t / 1.2) is followed within 1e-3 rad for 3 s."""
    hip = Sine(0.3, 1.2)
    twin = hurex_mj.KneeTwin(hip=hip)
    twin.reset(knee=0.0, pressures_bar=(2.0, 2.0))
    errs = []
    with twin.callbacks():
        for _ in range(3000):
            twin.step((0.0, 0.0), duration=0.001)
            errs.append(twin.hip - 0.3 * math.sin(2 * math.pi * twin.time / 1.2))
    err = np.max(np.abs(errs))
    print(f"\nhip tracking: max error {err:.3e} rad")
    record_property("hip_tracking_err_rad", err)
    assert err < 1e-3


def test_thigh_swing_moves_passive_shank(record_property):
    """With slack cables (0 bar gauge, valves closed) the shank swings only by the thigh's
    motion; compared with scipy of the exact moving-hip knee equation (module docstring)."""
    amp, period = 0.3, 1.2
    w = 2 * math.pi / period
    twin = hurex_mj.KneeTwin(hip=Sine(amp, period))
    twin.reset(knee=0.0, pressures_bar=(0.0, 0.0))
    log, forces = [], []
    with twin.callbacks():
        for _ in range(300):
            twin.step((0.0, 0.0), duration=0.01)
            log.append(twin.knee)
            forces.append(twin.cable_forces.copy())
    log, forces = np.array(log), np.array(forces)
    assert np.all(forces == 0.0), "the cables must be slack for this reduced model"

    def rhs(t, y):
        th_k, om = y
        th, thd, thdd = amp * math.sin(w * t), amp * w * math.cos(w * t), -amp * w * w * math.sin(w * t)
        acc = (-B * om - G * math.sin(th + th_k) - J * thdd
               - M * (L / 2) * L_THIGH * (thdd * math.cos(th_k) + thd**2 * math.sin(th_k))) / J
        return [om, acc]

    t_eval = 0.01 * np.arange(1, 301)
    sol = solve_ivp(rhs, (0, 3.0), [0.0, 0.0], method="DOP853", t_eval=t_eval, rtol=1e-10, atol=1e-12)
    assert sol.success
    err = np.degrees(np.max(np.abs(log - sol.y[0])))
    print(f"\nthigh swing: knee swing {np.degrees(np.ptp(sol.y[0])):.1f} deg peak-to-peak, "
          f"max error {err:.4f} deg")
    record_property("thigh_swing_err_deg", err)
    assert np.degrees(np.ptp(sol.y[0])) > 5.0       # the shank really swings
    assert err < 0.05
