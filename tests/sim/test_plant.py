"""The drive plant (``[plant] model = "diff_drive"``): the pure drive functions of
:mod:`vision_transport.sim.drive` without pybullet, Borenstein & Feng's UMBmark recovering
the drawn calibration, and the ``[plant]`` table's bad input and warnings."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision_transport.cli import main
from vision_transport.config import load_scenario
from vision_transport.config.control_params import scenario_warnings
from vision_transport.config.plant import PlantConfig, wheel_speed_limit
from vision_transport.errors import ConfigError
from vision_transport.onboard.localisation import PoseFusion
from vision_transport.sim.drive import (
    Calibration,
    DriveLimits,
    DriveState,
    arc,
    draw_calibration,
    drive_limits,
    drive_step,
    odometry_from_ticks,
    read_encoders,
    true_increment,
    wheel_step,
    wheel_targets,
)

R, B = 0.033, 0.287
NOMINAL = Calibration(R, R, B)


# -- the wheels ----------------------------------------------------------------------------


@pytest.mark.parametrize("tau", [0.05, 0.2, 0.5])
def test_step_response_reaches_63_percent_at_tau(tau):
    dt, target = 0.01, np.array([10.0, -4.0])
    limits = DriveLimits(tau, math.inf, 100.0)
    speed, t, at_tau = np.zeros(2), 0.0, None
    while t < 3 * tau:
        speed, _ = wheel_step(speed, target, limits, dt)
        t += dt
        if at_tau is None and t >= tau - 1e-12:
            at_tau = speed.copy()
    # Within a step of tau: between the response a step before and a step after.
    lo, hi = 1 - math.exp(-(tau - dt) / tau), 1 - math.exp(-(tau + dt) / tau)
    assert np.all(at_tau / target >= lo - 1e-9) and np.all(at_tau / target <= hi + 1e-9)
    assert np.allclose(at_tau / target, 1 - math.exp(-1), atol=1e-9)


def test_acceleration_limit_ramps_then_lags():
    limits = DriveLimits(0.1, 20.0, 100.0)
    speed, angle = wheel_step(np.zeros(2), np.array([10.0, 10.0]), limits, 0.05)
    assert np.allclose(speed, 1.0)  # 20 rad/s^2 x 0.05 s: on the ramp
    assert np.allclose(angle, 0.5 * 20.0 * 0.05 ** 2)
    # Close to the target (|error| < a tau = 2 rad/s) the lag alone acts.
    speed, _ = wheel_step(np.array([9.0, 9.0]), np.array([10.0, 10.0]), limits, 0.05)
    assert np.allclose(speed, 10.0 - math.exp(-0.5))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-3.0, 3.0), st.floats(-6.0, 6.0)), min_size=1,
                max_size=40),
       st.floats(0.0, 0.3), st.floats(0.5, 10.0))
def test_wheels_never_exceed_their_limits(commands, tau, accel):
    plant = PlantConfig(model="diff_drive", motor_tau_s=tau, wheel_accel_max_mps2=accel)
    limits = drive_limits(plant, wheel_speed_limit(plant, 1.2, 2.6))
    state, dt, rng = DriveState(), 0.05, np.random.default_rng(0)
    for v, w in commands:
        before = state.speed.copy()
        drive_step(state, v, w, plant, limits, NOMINAL, dt, rng, None)
        assert np.all(np.abs(state.speed) <= limits.speed_radps * (1 + 1e-12))
        assert np.all(np.abs(state.speed - before) <= limits.accel_radps2 * dt * (1 + 1e-9))


def test_turn_at_full_speed_is_cut_and_the_cut_recorded():
    plant = PlantConfig(model="diff_drive")
    top = wheel_speed_limit(plant, 1.2, 2.618)
    assert top == pytest.approx(1.2)  # [limits] v_bar: the datasheet's straight speed
    limits = drive_limits(plant, top)
    target, cut_v, cut_w = wheel_targets(1.2, 2.618, R, B, limits.speed_radps)
    assert np.max(np.abs(target)) == pytest.approx(limits.speed_radps)
    scale = 1.2 / (1.2 + 2.618 * B / 2)  # the outer wheel at its limit
    assert (cut_v, cut_w) == pytest.approx((1.2 * (1 - scale), 2.618 * (1 - scale)))
    # The curvature is kept: what is left of (v, omega) turns on the commanded arc.
    assert (1.2 - cut_v) / (2.618 - cut_w) == pytest.approx(1.2 / 2.618)
    out = drive_step(DriveState(), 1.2, 2.618, plant, limits, NOMINAL, 0.05, None, None)
    assert (out.cut_v_mps, out.cut_omega_radps) == pytest.approx((cut_v, cut_w))
    # A command within the wheels' reach is not cut.
    assert wheel_targets(1.2, 0.0, R, B, limits.speed_radps)[1:] == (0.0, 0.0)


def test_stalled_wheels_stop_within_the_lag():
    plant = PlantConfig(model="diff_drive", motor_tau_s=0.1)
    limits = drive_limits(plant, 1.2)
    state = DriveState(speed=np.array([20.0, 20.0]))
    for _ in range(20):  # 1 s = 10 tau
        out = drive_step(state, 1.0, 0.0, plant, limits, NOMINAL, 0.05, None, None,
                         stalled=True)
    assert np.all(np.abs(state.speed) < 1e-3 * 20.0) and out.cut_v_mps == 0.0


# -- odometry ------------------------------------------------------------------------------


@pytest.mark.parametrize("ticks", [16, 256, 4096])
def test_encoders_count_whole_ticks(ticks):
    state = DriveState(angle=np.array([1.0, -1.0]))
    counted = read_encoders(state, ticks)
    assert list(counted) == [math.floor(ticks / (2 * math.pi)),
                             math.floor(-ticks / (2 * math.pi))]
    assert list(read_encoders(state, ticks)) == [0, 0]


def test_fewer_ticks_give_coarser_odometry():
    plant = PlantConfig(model="diff_drive", alpha1=0, alpha2=0, alpha3=0, alpha4=0)
    errors = {}
    for ticks in (32, 512, 4096):
        p = PlantConfig(**{**plant.__dict__, "encoder_ticks_per_rev": ticks})
        limits, state, worst = drive_limits(p, 2.0), DriveState(), 0.0
        for k in range(200):
            v, w = 0.3 + 0.2 * math.sin(k / 7), 0.5 * math.cos(k / 11)
            out = drive_step(state, v, w, p, limits, NOMINAL, 0.05, None, None)
            worst = max(worst, abs(out.odom_v_mps - out.distance_m / 0.05))
        errors[ticks] = worst
    assert errors[32] > errors[512] > errors[4096]
    assert errors[4096] <= 2 * math.pi * R / 4096 / 0.05 + 1e-12  # one tick per step


def test_odometry_uses_the_nominal_geometry():
    ticks = np.array([4096, 8192])
    v, w = odometry_from_ticks(ticks, 4096, R, B, 1.0)
    assert v == pytest.approx(1.5 * 2 * math.pi * R)
    assert w == pytest.approx(2 * math.pi * R / B)


def test_gyro_reads_the_true_turn_with_bias_and_noise():
    plant = PlantConfig(model="diff_drive", gyro=True, gyro_noise_std_radps=0.0)
    cal = Calibration(R, R * 1.01, B, gyro_bias_radps=0.003)
    limits = drive_limits(plant, 2.0)
    out = drive_step(DriveState(), 0.5, 0.0, plant, limits, cal, 0.05, None,
                     np.random.default_rng(1))
    assert out.odom_omega_radps == pytest.approx(out.turn_rad / 0.05 + 0.003)


def test_calibration_draws_follow_the_spreads():
    plant = PlantConfig(radius_spread=0.01, track_spread=0.02)
    cals = [draw_calibration(plant, np.random.default_rng(s)) for s in range(400)]
    radii = np.array([c.radius_left_m for c in cals]) / R - 1
    tracks = np.array([c.track_m for c in cals]) / B - 1
    assert np.std(radii) == pytest.approx(0.01, rel=0.15)
    assert np.std(tracks) == pytest.approx(0.02, rel=0.15)
    assert draw_calibration(plant, np.random.default_rng(3)) == cals[3]


# -- UMBmark (Borenstein & Feng 1996): the drawn E_d and E_b recovered ----------------------

SQUARE_M = 4.0  # UMBmark's 4 m x 4 m square


def _square(cal: Calibration, cw: bool, r_left: float, r_right: float, track: float
            ) -> np.ndarray:
    """The true end pose of a square driven open loop by the robot's own model (wheel
    radii and track): four legs of SQUARE_M and four 90-degree turns on the spot."""
    pose, s = np.zeros(3), (-1.0 if cw else 1.0)
    for _ in range(4):
        d, a = true_increment(np.array([SQUARE_M / r_left, SQUARE_M / r_right]), cal)
        pose = arc(pose, d, a)
        arc_len = 0.5 * math.pi * 0.5 * track
        d, a = true_increment(np.array([-s * arc_len / r_left, s * arc_len / r_right]), cal)
        pose = arc(pose, d, a)
    return pose


def umbmark_estimate(x_cw: float, x_ccw: float, square_m: float, track_m: float
                     ) -> tuple[float, float]:
    """Borenstein & Feng's closed form: alpha = (x_cw + x_ccw) / (-4 L), beta = (x_cw -
    x_ccw) / (-4 L), R = (L / 2) / sin(beta / 2), E_d = (R + b/2) / (R - b/2), E_b =
    (pi/2) / (pi/2 - alpha), from the return errors x of the clockwise and
    counter-clockwise squares."""
    alpha = (x_cw + x_ccw) / (-4.0 * square_m)
    beta = (x_cw - x_ccw) / (-4.0 * square_m)
    radius = (square_m / 2.0) / math.sin(beta / 2.0) if beta else math.inf
    e_d = 1.0 if math.isinf(radius) else (radius + track_m / 2) / (radius - track_m / 2)
    return e_d, (math.pi / 2) / (math.pi / 2 - alpha)


def umbmark_calibrate(cal: Calibration, passes: int = 3) -> tuple[float, float]:
    """E_d and E_b as the procedure finds them: the mean radius from a straight run (E_s),
    then UMBmark repeated with the corrected model (the closed form is first order, so
    one pass leaves a part of the error)."""
    r_mean = 0.5 * (cal.radius_left_m + cal.radius_right_m)  # E_s x r, a tape measure
    ratio, track = 1.0, B
    for _ in range(passes):
        r_left, r_right = 2 * r_mean / (1 + ratio), 2 * r_mean * ratio / (1 + ratio)
        x_cw = _square(cal, True, r_left, r_right, track)[0]
        x_ccw = _square(cal, False, r_left, r_right, track)[0]
        e_d, e_b = umbmark_estimate(x_cw, x_ccw, SQUARE_M, track)
        ratio, track = ratio * e_d, track * e_b
    return ratio, track / B


def test_umbmark_recovers_the_drawn_calibration_on_200_seeds():
    plant = PlantConfig(model="diff_drive")
    spread_ed = math.sqrt(2) * plant.radius_spread  # of r_right / r_left
    for seed in range(200):
        cal = draw_calibration(plant, np.random.default_rng(seed))
        e_d, e_b = umbmark_calibrate(cal)
        assert abs(e_d - cal.e_d) <= 0.1 * spread_ed, seed
        assert abs(e_b - cal.e_b(B)) <= 0.1 * plant.track_spread, seed


# -- the leader's fix ----------------------------------------------------------------------


def test_fusion_pulls_towards_the_fix_by_its_variance():
    fusion = PoseFusion(PlantConfig(fix_noise_xy_m=0.1, fix_noise_theta_rad=0.1))
    pose = np.array([1.0, 0.0, 0.0])
    assert np.allclose(fusion.correct(pose, np.array([2.0, 1.0, 0.5])), pose)  # P = 0
    for _ in range(100):
        fusion.predict(0.05, 0.01)
    k = fusion.var_xy / (fusion.var_xy + 0.01)
    out = fusion.correct(pose, np.array([2.0, 1.0, 0.5]))
    assert out[:2] == pytest.approx([1.0 + k, k]) and 0.0 < out[2] < 0.5


# -- bad input and warnings ----------------------------------------------------------------


@pytest.mark.parametrize(("override", "key"), [
    ("plant.motor_tau_s=-0.1", "plant.motor_tau_s"),
    ("plant.wheel_radius_m=0", "plant.wheel_radius_m"),
    ("plant.track_m=0.1", "plant.track_m"),
    ("plant.track_m=0.9", "plant.track_m"),
    ("plant.encoder_ticks_per_rev=0", "plant.encoder_ticks_per_rev"),
    ("plant.model='tank'", "plant.model"),
])
def test_bad_plant_values_name_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        load_scenario("paper-sim", ["plant.model='diff_drive'", override])
    assert err.value.key == key
    assert "\n" not in str(err.value)


def test_bad_plant_value_exits_2_from_the_cli(capsys, tmp_path):
    code = main(["run", "paper-sim", "--set", "plant.model=diff_drive", "--set",
                 "plant.track_m=0.1", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and "plant.track_m" in err and "narrower" in err
    assert len(err.strip().splitlines()) == 1


def test_ideal_plant_ignores_the_drive_geometry():
    sc = load_scenario("paper-sim", ["plant.model=ideal", "plant.track_m=0.1"])
    assert sc.plant.ideal


def test_wheel_limits_below_the_limits_warn_what_is_cut():
    sc = load_scenario("paper-experiment", ["plant.model=diff_drive",
                                            "plant.wheel_speed_max_mps=0.26"])
    text = [w for w in scenario_warnings(sc) if w.startswith("plant.")]
    assert len(text) == 2
    assert "straight runs are cut to 0.26 m/s" in text[0]
    assert "turns are cut to 1.81 rad/s" in text[1]
    derived = load_scenario("paper-experiment", ["plant.model=diff_drive"])
    assert not [w for w in scenario_warnings(derived) if w.startswith("plant.")]
    ideal = load_scenario("paper-experiment", ["plant.model=ideal",
                                          "plant.wheel_speed_max_mps=0.26"])
    assert not [w for w in scenario_warnings(ideal) if w.startswith("plant.")]
