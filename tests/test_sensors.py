"""Sensor models: each bias, scale error, lag, latency, rate and noise setting shows up in the
sampled signal as configured (long samples, fixed seeds)."""
import dataclasses
import math

import numpy as np
import pytest

from tow_sim.core.sensors import (AccelerometerConfig, CableAngleSensorConfig, RateGyroConfig, Sensors,
                                  SensorsConfig, TensionSensorConfig, VerticalGyroConfig, quat_to_dcm)
from tow_sim.core.types import PlantOutputs, TugState

RATE = 100.0
Z3 = np.zeros(3)


def tug(quat=(1.0, 0.0, 0.0, 0.0)):
    return TugState(t=0.0, pos_ned=Z3, vel_ned=np.array([100.0, 0, 0]), acc_ned=Z3, quat=np.array(quat, float),
                    euler=Z3, omega_body=Z3, p_pos_ned=Z3, p_vel_ned=Z3, p_acc_ned=Z3)


def outputs(t=0.0, omega=(0.01, 0.02, -0.03), f=(1.0, -2.0, -9.0), euler=(0.1, 0.05, 0.0),
            F_tug=(-300.0, 20.0, 150.0), quat=(1.0, 0.0, 0.0, 0.0), phi_t=0.3, theta_t=0.5):
    return PlantOutputs(
        t=t, tug=tug(quat), veh_pos_ned=Z3, veh_vel_ned=Z3, veh_acc_ned=Z3, veh_quat=np.array([1.0, 0, 0, 0]),
        veh_euler=np.array(euler, float), veh_omega_body=np.array(omega, float), veh_omega_dot_body=Z3,
        specific_force_body=np.array(f, float), alpha=0.0, beta=0.0, airspeed=100.0, air_vel_ned=Z3,
        aero_force_body=Z3, aero_moment_body=Z3, node_pos_ned=np.zeros((1, 3)), node_vel_ned=np.zeros((1, 3)),
        attach_pos_ned=Z3, tensions=np.zeros(1), force_on_tug_ned=np.array(F_tug, float),
        force_on_vehicle_ned=Z3, reel_length=50.0, reel_rate=0.0, surfaces=Z3, surfaces_cmd=Z3,
        cable_phi_t=phi_t, cable_theta_t=theta_t)


def test_ideal_sensors_report_truth():
    s = Sensors(SensorsConfig(), RATE, seed=1)
    m = s.sample(outputs())
    assert (m.p, m.q, m.r) == pytest.approx((0.01, 0.02, -0.03))
    assert (m.fx, m.fy, m.fz) == pytest.approx((1.0, -2.0, -9.0))
    assert (m.phi, m.theta) == pytest.approx((0.1, 0.05))
    assert (m.phi_t, m.theta_t) == pytest.approx((0.3, 0.5))
    assert m.tension_N == pytest.approx(np.linalg.norm([-300.0, 20.0, 150.0]))


def test_bias_scale_noise_statistics():
    cfg = SensorsConfig(
        rate_gyro=RateGyroConfig(scale_error=0.02, bias_radps=(0.001, -0.002, 0.003), noise_std_radps=0.01),
        accelerometer=AccelerometerConfig(scale_error=-0.03, bias_mps2=(0.1, 0.2, -0.3), noise_std_mps2=0.05),
        vertical_gyro=VerticalGyroConfig(scale_error=0.01, bias_rad=(0.002, -0.001), noise_std_rad=0.003),
        cable_angle=CableAngleSensorConfig(scale_error=0.05, bias_rad=(0.01, -0.02), noise_std_rad=0.004),
        tension=TensionSensorConfig(scale_error=0.04, bias_N=5.0, noise_std_N=2.0))
    s = Sensors(cfg, RATE, seed=7)
    o = outputs()
    ms = [s.sample(o) for _ in range(20000)]
    w = np.array([[m.p, m.q, m.r] for m in ms])
    a = np.array([[m.fx, m.fy, m.fz] for m in ms])
    v = np.array([[m.phi, m.theta] for m in ms])
    ca = np.array([[m.phi_t, m.theta_t] for m in ms])
    T = np.array([m.tension_N for m in ms])
    se = 1.0 / math.sqrt(len(ms))
    assert np.allclose(w.mean(0), 1.02 * np.array([0.01, 0.02, -0.03]) + [0.001, -0.002, 0.003], atol=4 * 0.01 * se)
    assert np.allclose(w.std(0), 0.01, rtol=0.03)
    assert np.allclose(a.mean(0), 0.97 * np.array([1.0, -2.0, -9.0]) + [0.1, 0.2, -0.3], atol=4 * 0.05 * se)
    assert np.allclose(a.std(0), 0.05, rtol=0.03)
    assert np.allclose(v.mean(0), 1.01 * np.array([0.1, 0.05]) + [0.002, -0.001], atol=4 * 0.003 * se)
    assert np.allclose(v.std(0), 0.003, rtol=0.03)
    assert np.allclose(ca.mean(0), 1.05 * np.array([0.3, 0.5]) + [0.01, -0.02], atol=4 * 0.004 * se)
    F = np.linalg.norm([-300.0, 20.0, 150.0])
    assert T.mean() == pytest.approx(1.04 * F + 5.0, abs=0.2)
    assert T.std() == pytest.approx(2.0, rel=0.05)          # radial component of isotropic noise


def test_same_seed_repeats_different_seed_differs():
    cfg = SensorsConfig(rate_gyro=RateGyroConfig(noise_std_radps=0.01))
    o = outputs()
    a = [Sensors(cfg, RATE, seed=3).sample(o).q for _ in range(1)]
    s1, s2, s3 = Sensors(cfg, RATE, 3), Sensors(cfg, RATE, 3), Sensors(cfg, RATE, 4)
    x1 = [s1.sample(o).q for _ in range(50)]
    x2 = [s2.sample(o).q for _ in range(50)]
    x3 = [s3.sample(o).q for _ in range(50)]
    assert x1 == x2 and x1 != x3 and a[0] == x1[0]


def test_vertical_gyro_offset_reduced_by_gain_adjustment():
    cfg = SensorsConfig(vertical_gyro=VerticalGyroConfig(offset_rad=math.radians(1.0)))
    m = Sensors(cfg, RATE, 0).sample(outputs(euler=(0.0, 0.0, 0.0)))
    assert math.degrees(m.phi) == pytest.approx(0.1)       # n K_VG / K'_VG, Table 2 / Eq. (17)


def test_accelerometer_lag_188_4():
    s = Sensors(SensorsConfig(), RATE, 0)
    s.sample(outputs(f=(0.0, 0.0, 0.0)))                   # starts in steady state at 0
    y = np.array([s.sample(outputs(f=(0.0, 0.0, -10.0))).fz for _ in range(10)]) / -10.0
    # exact ZOH discretisation of 188.4/(s+188.4): 1 - y_k = exp(-188.4 dt (k+1))
    ratio = (1.0 - y[1:5]) / (1.0 - y[:4])
    a_est = -np.log(ratio) * RATE
    assert np.allclose(a_est, 188.4, rtol=1e-6)
    assert y[0] == pytest.approx(1.0 - math.exp(-188.4 / RATE))


def test_latency_integer_periods_and_sample_and_hold():
    cfg = SensorsConfig(rate_gyro=RateGyroConfig(latency_s=0.034),        # rounds to 3 periods
                        cable_angle=CableAngleSensorConfig(rate_hz=25.0))  # every 4th period
    s = Sensors(cfg, RATE, 0)
    q = [s.sample(outputs(t=k / RATE, omega=(0.0, float(k), 0.0), phi_t=float(k))) for k in range(12)]
    qs = [m.q for m in q]
    assert qs[3:] == [float(k - 3) for k in range(3, 12)]
    assert qs[:3] == [0.0, 0.0, 0.0]
    assert [m.phi_t for m in q] == [0.0] * 4 + [4.0] * 4 + [8.0] * 4


def test_tension_rotated_into_tug_body_axes():
    ang = math.radians(30.0)           # tug yawed 30 deg right
    quat = (math.cos(ang / 2), 0.0, 0.0, math.sin(ang / 2))
    F_ned = np.array([-300.0, 0.0, 100.0])
    m = Sensors(SensorsConfig(), RATE, 0).sample(outputs(F_tug=F_ned, quat=quat))
    R = quat_to_dcm(np.array(quat))
    assert np.allclose(R @ m.tension_body_N, F_ned)
    # a pull towards -x_NED (south) seen from a tug heading 30 deg east of north: y_body = +300 sin 30
    assert m.tension_body_N[1] == pytest.approx(300.0 * math.sin(ang))
    assert m.tension_N == pytest.approx(np.linalg.norm(F_ned))


def test_config_builds_from_yaml(tmp_path):
    from tow_runtime.config import load_config
    p = tmp_path / "s.yaml"
    p.write_text("rate_gyro: {noise_std_radps: 0.001}\nvertical_gyro: {offset_rad: 0.01745}\n")
    cfg = load_config(SensorsConfig, str(p))
    assert cfg.rate_gyro.noise_std_radps == 0.001 and cfg.accelerometer.lag_radps == 188.4
    p.write_text("rate_gyro: {noise: 0.001}\n")
    with pytest.raises(ValueError):
        load_config(SensorsConfig, str(p))
