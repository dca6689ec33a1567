"""Sensor models against their documented contract (tow_sim.core.sensors' module docstring),
each channel and each axis on its own, exactly (no noise) or against an independent model:

* value: (1 + scale_error) x + bias (+ the vertical gyro's offset n / K'_VG-gain factor on phi,
  Eq. (17); the load cell's bias along the force, its rotation R(q_tug)^T F checked against
  scipy's Rotation);
* accelerometer lag a/(s + a) discretised exactly (ZOH): y+ = e^(-a dt) y + (1 - e^(-a dt)) u,
  run every control period whatever the accelerometer's sample rate;
* sample-and-hold at round(control rate / sensor rate) periods and a latency of
  round(latency_s * rate) periods, checked against out_k = x[floor(max(k - L, 0) / N) N];
* noise: one numpy Generator per sensor, spawned from the seed in SENSOR_ORDER, drawn at the
  sensor's own sample instants only;
* sensor faults (dropout: NaN and the topic key in ``missing`` inside the window only).

Short, deterministic runs (a few hundred samples at most); written for issue 15's mutation run
of sensors.py (docs/testing.md)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tow_sim.core.faults import FaultConfig
from tow_sim.core.sensors import (SENSOR_ORDER, AccelerometerConfig, CableAngleSensorConfig, RateGyroConfig,
                                  Sensors, SensorsConfig, TensionSensorConfig, VerticalGyroConfig)

RATE = 100.0


def out(t=0.0, w=(0.011, -0.023, 0.037), f=(1.5, -2.5, -9.5), e=(0.12, -0.07, 0.4), q=(1.0, 0.0, 0.0, 0.0),
        F=(-300.0, 40.0, 150.0), phi_t=0.21, theta_t=0.43):
    """The fields of PlantOutputs the sensors read (a stand-in: the sensors must read only these)."""
    return SimpleNamespace(t=t, veh_omega_body=np.array(w, float), specific_force_body=np.array(f, float),
                           veh_euler=np.array(e, float), tug=SimpleNamespace(quat=np.array(q, float)),
                           force_on_tug_ned=np.array(F, float), cable_phi_t=phi_t, cable_theta_t=theta_t)


def vals(m):
    return dict(w=(m.p, m.q, m.r), f=(m.fx, m.fy, m.fz), v=(m.phi, m.theta),
                T=(*np.asarray(m.tension_body_N, float), m.tension_N), c=(m.phi_t, m.theta_t))


def scipy_R(q):
    """body -> NED rotation of a scalar-first quaternion (scipy is scalar-last, normalises)."""
    return Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()


# --------------------------------------------------------------------------- values, exactly
def test_each_channel_and_axis_is_its_own_scale_and_bias():
    cfg = SensorsConfig(
        rate_gyro=RateGyroConfig(scale_error=0.02, bias_radps=(0.001, -0.002, 0.004)),
        accelerometer=AccelerometerConfig(scale_error=-0.03, bias_mps2=(0.1, 0.2, -0.3)),
        vertical_gyro=VerticalGyroConfig(scale_error=0.01, bias_rad=(0.002, -0.005), offset_rad=0.02, gain_factor=4.0),
        tension=TensionSensorConfig(scale_error=0.04, bias_N=5.0),
        cable_angle=CableAngleSensorConfig(scale_error=0.05, bias_rad=(0.01, -0.02)))
    qt = np.array([0.9, 0.2, -0.3, 0.25]) * 3.7              # not normalised: the sensor normalises
    o = out(t=1.25, q=qt)
    m = Sensors(cfg, RATE, seed=3).sample(o)
    assert m.t == 1.25 and m.missing == ()
    w, f, e = o.veh_omega_body, o.specific_force_body, o.veh_euler
    assert (m.p, m.q, m.r) == pytest.approx(tuple(1.02 * w + [0.001, -0.002, 0.004]), abs=1e-15)
    # the accelerometer starts in steady state with its first input
    assert (m.fx, m.fy, m.fz) == pytest.approx(tuple(0.97 * f + [0.1, 0.2, -0.3]), abs=1e-14)
    # Eq. (17): the offset n enters after the gain adjustment: n / gain_factor, on the roll angle only
    assert m.phi == pytest.approx(1.01 * e[0] + 0.02 / 4.0 + 0.002, abs=1e-15)
    assert m.theta == pytest.approx(1.01 * e[1] - 0.005, abs=1e-15)
    assert (m.phi_t, m.theta_t) == pytest.approx((1.05 * 0.21 + 0.01, 1.05 * 0.43 - 0.02), abs=1e-15)
    # load cell: the force on the tug in tug body axes, (1 + s) F_b + b F_b / |F_b|
    Fb = scipy_R(qt).T @ o.force_on_tug_ned
    nF = np.linalg.norm(Fb)
    exp = 1.04 * Fb + 5.0 * Fb / nF
    assert np.allclose(m.tension_body_N, exp, rtol=0, atol=1e-11)
    assert m.tension_N == pytest.approx(1.04 * nF + 5.0, abs=1e-11)


def test_ideal_sensors_read_lists_and_other_dtypes_as_floats():
    """The PlantOutputs fields may come as lists, tuples or other dtypes (rebuilt from wire messages)."""
    o = out()
    o2 = SimpleNamespace(**vars(o))
    o2.veh_omega_body = [0, 1, -2]                          # ints
    o2.specific_force_body = np.array([1.5, -2.5, -9.5], np.float32)
    o2.veh_euler = (0.12, -0.07, 0.4)                       # a tuple
    o2.force_on_tug_ned = [-300, 40, 150]
    o2.tug = SimpleNamespace(quat=[1, 0, 0, 0])
    m = Sensors(SensorsConfig(), RATE).sample(o2)
    assert (m.p, m.q, m.r) == (0.0, 1.0, -2.0) and all(type(x) is float for x in (m.p, m.q, m.r))
    assert (m.fx, m.fy, m.fz) == pytest.approx((1.5, -2.5, -9.5), rel=1e-7)
    assert (m.phi, m.theta) == (0.12, -0.07)
    assert np.array_equal(m.tension_body_N, [-300.0, 40.0, 150.0]) and m.tension_N == pytest.approx(math.sqrt(300**2 + 40**2 + 150**2))


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_tension_rotation_for_random_tug_attitudes_against_scipy(seed):
    rng = np.random.default_rng(100 + seed)
    q = rng.normal(size=4)
    F = rng.normal(size=3) * 1000.0
    m = Sensors(SensorsConfig(), RATE).sample(out(q=q, F=F))
    Fb = scipy_R(q).T @ F
    assert np.allclose(m.tension_body_N, Fb, rtol=0, atol=1e-9)
    assert m.tension_N == pytest.approx(np.linalg.norm(F), rel=1e-13)


def test_slack_cable_reads_zero_with_a_bias_and_no_nan():
    """|F| = 0: the bias has no direction to act along; the load cell reads 0, not NaN.  A small
    force (0.5 N, below any unit) still gets the bias along it."""
    cfg = SensorsConfig(tension=TensionSensorConfig(bias_N=7.0, scale_error=0.1))
    m = Sensors(cfg, RATE).sample(out(F=(0.0, 0.0, 0.0)))
    assert list(m.tension_body_N) == [0.0, 0.0, 0.0] and m.tension_N == 0.0
    m = Sensors(cfg, RATE).sample(out(F=(0.0, -0.3, 0.4)))
    assert np.allclose(m.tension_body_N, [0.0, -0.3 * 15.1, 0.4 * 15.1], rtol=1e-14)   # (1.1 + 7 / 0.5) F
    assert m.tension_N == pytest.approx(1.1 * 0.5 + 7.0, rel=1e-14)


# --------------------------------------------------------------------------- accelerometer lag
def test_accelerometer_lag_every_axis_exact_zoh_from_a_reset_state():
    a, rate = 50.0, 200.0
    cfg = SensorsConfig(accelerometer=AccelerometerConfig(lag_radps=a))
    s = Sensors(cfg, rate)
    y0 = np.array([2.0, -1.0, -9.0])
    s.reset_lag(y0)
    assert np.array_equal(s.acc_state, y0)
    u = np.array([-4.0, 3.0, -20.0])
    ph = math.exp(-a / rate)
    for k in range(1, 8):
        m = s.sample(out(f=u))
        # closed form of the step response from y0: u + (y0 - u) e^(-a k dt)
        exp = u + (y0 - u) * ph ** k
        assert (m.fx, m.fy, m.fz) == pytest.approx(tuple(exp), rel=1e-13, abs=1e-13)
    # a continuous first-order lag crosses 63.2 % of the step at t = 1/a = 4 dt
    s.reset_lag(np.zeros(3))
    y = [s.sample(out(f=(0.0, 0.0, 1.0))).fz for _ in range(4)]
    assert y[-1] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)


def test_accelerometer_lag_runs_every_control_period_at_a_lower_sample_rate():
    a = 100.0
    cfg = SensorsConfig(accelerometer=AccelerometerConfig(lag_radps=a, rate_hz=50.0))   # every 2nd period
    s = Sensors(cfg, RATE)
    s.reset_lag(np.zeros(3))
    fz = [s.sample(out(f=(0.0, 0.0, 1.0))).fz for _ in range(6)]
    lag = [1.0 - math.exp(-a * (k + 1) / RATE) for k in range(6)]
    # held at ticks 0, 2, 4: the lag's value after 1, 3, 5 periods (it ran in between)
    assert fz == pytest.approx([lag[0], lag[0], lag[2], lag[2], lag[4], lag[4]], rel=1e-13)


# --------------------------------------------------------------------------- sample-and-hold, latency
def _held_delayed(x, every, lat):
    return [x[(max(k - lat, 0) // every) * every] for k in range(len(x))]


@pytest.mark.parametrize("rate_hz, every", [(None, 1), (100.0, 1), (250.0, 1), (80.0, 1), (60.0, 2), (30.0, 3),
                                            (20.0, 5)])
@pytest.mark.parametrize("latency_s, lat", [(0.0, 0), (0.016, 2), (0.034, 3)])
def test_sample_and_hold_and_latency_of_every_channel(rate_hz, every, latency_s, lat):
    kw = dict(rate_hz=rate_hz, latency_s=latency_s)
    cfg = SensorsConfig(rate_gyro=RateGyroConfig(**kw), accelerometer=AccelerometerConfig(lag_radps=1e6, **kw),
                        vertical_gyro=VerticalGyroConfig(**kw), tension=TensionSensorConfig(**kw),
                        cable_angle=CableAngleSensorConfig(**kw))
    s = Sensors(cfg, RATE)
    n = 16
    x = [float(k + 1) for k in range(n)]
    ms = [s.sample(out(t=k / RATE, w=(x[k], 0, 0), f=(0, x[k], 0), e=(0, x[k], 0), F=(0, 0, x[k]), theta_t=x[k]))
          for k in range(n)]
    exp = _held_delayed(x, every, lat)
    assert [m.p for m in ms] == exp
    assert [m.fy for m in ms] == pytest.approx(exp, rel=1e-12)         # lag e^(-1e4) ~ 0: the input
    assert [m.theta for m in ms] == exp
    assert [m.tension_N for m in ms] == exp
    assert [m.theta_t for m in ms] == exp
    assert [m.t for m in ms] == [k / RATE for k in range(n)]            # the stamp is the sample's tick


def test_channels_have_their_own_rates_and_latencies():
    cfg = SensorsConfig(rate_gyro=RateGyroConfig(latency_s=0.01), accelerometer=AccelerometerConfig(rate_hz=50.0, lag_radps=1e6),
                        vertical_gyro=VerticalGyroConfig(latency_s=0.02), tension=TensionSensorConfig(rate_hz=25.0),
                        cable_angle=CableAngleSensorConfig(latency_s=0.03, rate_hz=50.0))
    s = Sensors(cfg, RATE)
    x = [float(k + 1) for k in range(12)]
    ms = [s.sample(out(w=(0, 0, v), f=(v, 0, 0), e=(v, 0, 0), F=(v, 0, 0), phi_t=v)) for v in x]
    assert [m.r for m in ms] == _held_delayed(x, 1, 1)
    assert [m.fx for m in ms] == pytest.approx(_held_delayed(x, 2, 0), rel=1e-12)
    assert [m.phi for m in ms] == _held_delayed(x, 1, 2)
    assert [m.tension_N for m in ms] == _held_delayed(x, 4, 0)
    assert [m.phi_t for m in ms] == _held_delayed(x, 2, 3)


# --------------------------------------------------------------------------- noise
STD = {"rate_gyro": 0.01, "accelerometer": 0.05, "vertical_gyro": 0.003, "tension": 0.5, "cable_angle": 0.004}
NDRAW = {"rate_gyro": 3, "accelerometer": 3, "vertical_gyro": 2, "tension": 3, "cable_angle": 2}


def _noisy_cfg(**rates):
    return SensorsConfig(rate_gyro=RateGyroConfig(noise_std_radps=STD["rate_gyro"], rate_hz=rates.get("rate_gyro")),
                         accelerometer=AccelerometerConfig(noise_std_mps2=STD["accelerometer"], rate_hz=rates.get("accelerometer")),
                         vertical_gyro=VerticalGyroConfig(noise_std_rad=STD["vertical_gyro"], rate_hz=rates.get("vertical_gyro")),
                         tension=TensionSensorConfig(noise_std_N=STD["tension"], rate_hz=rates.get("tension")),
                         cable_angle=CableAngleSensorConfig(noise_std_rad=STD["cable_angle"], rate_hz=rates.get("cable_angle")))


def _streams(seed):
    kids = np.random.SeedSequence(seed).spawn(len(SENSOR_ORDER))
    return {name: np.random.default_rng(ss) for name, ss in zip(SENSOR_ORDER, kids)}


@pytest.mark.parametrize("seed", [0, 11])
def test_noise_is_one_generator_per_sensor_spawned_from_the_seed(seed):
    o = out(F=(0.0, 0.0, 500.0))                            # tug level: body axes = NED
    s = Sensors(_noisy_cfg(), RATE, seed) if seed else Sensors(_noisy_cfg(), RATE)   # default seed 0
    g = _streams(seed)
    truth = dict(w=tuple(o.veh_omega_body), f=tuple(o.specific_force_body), v=tuple(o.veh_euler[:2]),
                 T=(0.0, 0.0, 500.0), c=(0.21, 0.43))
    key = dict(zip(SENSOR_ORDER, "wfvTc"))
    for _ in range(5):
        got = vals(s.sample(o))
        for name in SENSOR_ORDER:
            n = g[name].normal(0.0, STD[name], NDRAW[name])
            exp = np.array(truth[key[name]]) + n
            assert got[key[name]][:len(exp)] == pytest.approx(tuple(exp), rel=1e-13, abs=1e-13), name
        # the load cell's magnitude is that of the noisy vector
        assert got["T"][3] == pytest.approx(float(np.linalg.norm(got["T"][:3])), rel=1e-14)


def test_noise_is_drawn_at_the_sensor_sample_instants_only():
    s = Sensors(_noisy_cfg(accelerometer=25.0, cable_angle=50.0), RATE, 5)
    g = _streams(5)
    o = out()
    ms = [s.sample(o) for _ in range(8)]
    fa = [m.fx for m in ms]
    ca = [m.phi_t for m in ms]
    exp_a = [o.specific_force_body[0] + g["accelerometer"].normal(0.0, STD["accelerometer"], 3)[0] for _ in range(2)]
    exp_c = [0.21 + g["cable_angle"].normal(0.0, STD["cable_angle"], 2)[0] for _ in range(4)]
    assert fa == pytest.approx([exp_a[0]] * 4 + [exp_a[1]] * 4, rel=1e-13)
    assert ca == pytest.approx([v for v in exp_c for _ in (0, 1)], rel=1e-13)


def test_noise_statistics_short_sample():
    """Moments of 4000 samples (independent of the seeding contract above): mean at the truth
    within 5 standard errors, std within 8 %, independent axes."""
    s = Sensors(_noisy_cfg(), RATE, 21)
    o = out()
    ms = [s.sample(o) for _ in range(4000)]
    w = np.array([vals(m)["w"] for m in ms])
    v = np.array([vals(m)["v"] for m in ms])
    se = 1.0 / math.sqrt(len(ms))
    assert np.allclose(w.mean(0), o.veh_omega_body, atol=5 * STD["rate_gyro"] * se)
    assert np.allclose(w.std(0), STD["rate_gyro"], rtol=0.08)
    assert np.allclose(v.std(0), STD["vertical_gyro"], rtol=0.08)
    assert abs(np.corrcoef(w.T)[0, 1]) < 0.1


# --------------------------------------------------------------------------- sensor faults
@pytest.mark.parametrize("target, key, field", [
    ("sensors.imu.gyro", "imu", ("w", "f")), ("sensors.vertical_gyro", "vertical_gyro", ("v",)),
    ("sensors.tension", "tension", ("T",)), ("sensors.cable_angle", "cable_angle", ("c",))])
def test_dropout_makes_the_topic_nan_and_missing_inside_its_window_only(target, key, field):
    faults = [FaultConfig(id="d", target=target, kind="dropout", start_s=0.02, end_s=0.05)]
    s = Sensors(SensorsConfig(), RATE, 0, faults=faults)
    ref = Sensors(SensorsConfig(), RATE, 0)
    for k in range(7):
        o = out(t=k / RATE, w=(0.0, 0.01 * k, 0.0))
        got, exp = vals(s.sample(o)), vals(ref.sample(o))
        inside = 2 <= k < 5
        for name in "wfvTc":
            if inside and name in field:
                assert all(math.isnan(x) for x in got[name]), (k, name)
            else:
                assert got[name] == pytest.approx(exp[name], abs=0), (k, name)
    # the keys reported
    s = Sensors(SensorsConfig(), RATE, 0, faults=faults)
    miss = [s.sample(out(t=k / RATE)).missing for k in range(7)]
    assert miss == [()] * 2 + [(key,)] * 3 + [()] * 2


def test_sensor_fault_acts_on_its_axis_and_a_non_sensor_fault_leaves_the_sensors_alone():
    faults = [FaultConfig(id="b", target="sensors.imu.gyro", kind="bias", value=0.5, axis="q", start_s=0.03),
              FaultConfig(id="a", target="actuators.elevator", kind="bias", value=0.1, start_s=0.0)]
    s = Sensors(SensorsConfig(), RATE, 0, faults=faults)
    q = [s.sample(out(t=k / RATE, w=(0.1, 0.2, 0.3))).q for k in range(6)]
    assert q == pytest.approx([0.2] * 3 + [0.7] * 3, abs=1e-15)
    s = Sensors(SensorsConfig(), RATE, 0, faults=faults[1:])
    assert s._fx is None and vals(s.sample(out())) == vals(Sensors(SensorsConfig(), RATE).sample(out()))


def test_sensor_faults_get_the_tick_the_seed_and_their_state_and_history():
    """A drift (offset rate * (t_k - t_on)), a stuck axis (the value at the first active tick), a
    delay (the nominal output 2 ticks earlier) and a noise fault (its own generator from the run's
    seed and the fault's id: faults.fault_rng, 256 draws per block) through Sensors.sample."""
    from tow_sim.core.faults import fault_rng
    faults = [FaultConfig(id="dr", target="sensors.imu.gyro", kind="drift", rate=0.5, axis="p", start_s=0.02),
              FaultConfig(id="st", target="sensors.vertical_gyro", kind="stuck", axis="theta", start_s=0.03),
              FaultConfig(id="de", target="sensors.cable_angle", kind="delay", ticks=2, axis="phi_t", start_s=0.0),
              FaultConfig(id="no", target="sensors.imu.accel", kind="noise", sigma=0.2, axis="y", start_s=0.0)]
    s = Sensors(SensorsConfig(), RATE, 9, faults=faults)
    z = fault_rng(9, "no").standard_normal((256, 1)) * 0.2
    for k in range(8):
        x = 0.1 * (k + 1)
        m = s.sample(out(t=k / RATE, w=(x, 0.0, 0.0), e=(0.0, x, 0.0), phi_t=x, f=(0.0, 0.0, -9.8)))
        assert m.p == pytest.approx(x + (0.5 * (k / RATE - 0.02) if k >= 2 else 0.0), abs=1e-15), k
        assert m.theta == pytest.approx(x if k < 3 else 0.4, abs=1e-15), k
        assert m.phi_t == pytest.approx(0.1 * (max(k - 2, 0) + 1), abs=1e-15), k
        assert m.fy == pytest.approx(z[k, 0], abs=1e-15), k
    # another seed, other noise; the same seed, the same
    a = [Sensors(SensorsConfig(), RATE, sd, faults=faults[3:]).sample(out()).fy for sd in (9, 9, 10)]
    assert a[0] == a[1] != a[2]


def test_the_measurements_type_is_imported_on_first_use(monkeypatch):
    """Sensors import tow_runtime.types lazily (the module itself stays free of it at import)."""
    import tow_sim.core.sensors as S
    from tow_runtime.types import Measurements
    monkeypatch.setattr(S, "_Measurements", None)
    m = Sensors(SensorsConfig(), RATE).sample(out())
    assert type(m) is Measurements and S._Measurements is Measurements
