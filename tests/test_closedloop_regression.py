"""Bit-for-bit regression of the closed loop (plant outputs -> sensors -> autopilot -> plant).

The reference ``tests/data/closedloop_regression.npz`` was recorded with the code before the
per-tick performance work (commit message: "closed-loop regression reference").  Every run below
must reproduce it exactly (``np.array_equal`` on float64, no tolerance):

* ``case1``  Case 1 (stationkeep, then the 45 deg maneuver from t = 2 s), 3 s
* ``case2``  Case 2 (SCAS mode, yaw-rate perturbation, retrieval with mass merges), 3 s
* ``case1n`` Case 1 with non-ideal sensors (scale errors, biases, noise, latency, slow sample
  rates on every channel), the lag-lead roll compensator and tight surface limits (clipping and
  integrator anti-windup), 3 s: the branches the nominal scenarios do not reach.
* ``case1_8s`` Case 1 for 8 s, as a SHA-256 digest only (maneuver completion at t = 6 s and the
  stationkeeping phase-in): the digest covers every PlantOutputs field, every Measurements field,
  the command and the autopilot status on every tick.

Per tick the arrays hold the surface command, all measurement fields, the vehicle state
(plant.y: c.g. position and velocity, quaternion, body rates, actuator states) and the time /
number of masses; the autopilot status (numeric entries, key order) is stored every 10th tick.

Regenerate (only when a behaviour change is intended):  python tests/test_closedloop_regression.py --regen
"""
from __future__ import annotations

import hashlib
import math
import os
import struct
import sys
from dataclasses import fields, is_dataclass
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "closedloop_regression.npz"

NOISY = [
    "sensors.rate_gyro.scale_error=0.02", "sensors.rate_gyro.bias_radps=[0.001,-0.002,0.003]",
    "sensors.rate_gyro.noise_std_radps=0.002", "sensors.rate_gyro.latency_s=0.02",
    "sensors.accelerometer.scale_error=-0.03", "sensors.accelerometer.bias_mps2=[0.1,0.2,-0.3]",
    "sensors.accelerometer.noise_std_mps2=0.05", "sensors.accelerometer.rate_hz=50.0",
    "sensors.vertical_gyro.scale_error=0.01", "sensors.vertical_gyro.bias_rad=[0.002,-0.001]",
    "sensors.vertical_gyro.noise_std_rad=0.001", "sensors.vertical_gyro.offset_rad=0.0174533",
    "sensors.vertical_gyro.latency_s=0.01",
    "sensors.tension.scale_error=0.04", "sensors.tension.bias_N=5.0", "sensors.tension.noise_std_N=2.0",
    "sensors.tension.rate_hz=25.0", "sensors.tension.latency_s=0.03",
    "sensors.cable_angle.scale_error=0.05", "sensors.cable_angle.bias_rad=[0.01,-0.02]",
    "sensors.cable_angle.noise_std_rad=0.004", "sensors.cable_angle.rate_hz=20.0",
    "autopilot.roll.compensator=lag_lead",
    "autopilot.limits.aileron_max_rad=0.01", "autopilot.limits.elevator_max_rad=0.02",
    "autopilot.limits.rudder_max_rad=0.015",
]

RUNS = {
    "case1": ("case1_lateral_maneuver.yaml", [], 3.0),
    "case2": ("case2_retrieval.yaml", [], 3.0),
    # the elevator limit below the trim elevator (paper lumping, Theta_T = 45 deg in tug-fixed axes:
    # 0.0086 deg = 0.00015 rad; 0.0062 rad in the heading axes before), so that pitch saturates as it
    # did with the midpoint trim (1.16 deg); case1n_midpoint keeps NOISY as it was
    "case1n": ("case1_lateral_maneuver.yaml", NOISY + ["autopilot.limits.elevator_max_rad=0.0001"], 3.0),
}
# The settings before issue 16 (midpoint drag lumping, its trim table, the 20 deg aileron): with
# them the runs reproduce the references recorded before the paper's lumping became the default,
# bit for bit (the ``*_midpoint`` digests below were checked equal to those references when they
# were regenerated): the issue-16 change is provably only the lumping and the aileron limit.
MIDPOINT = ["cable.drag_lumping=midpoint",
            "autopilot.trim_table=" + str(ROOT / "config" / "trim_tables" / "paper_vehicle_50m_midpoint.json"),
            "actuator.aileron_max_deflection_rad=0.349", "autopilot.limits.aileron_max_rad=0.35"]
DIGEST_RUNS = {"case1_8s": ("case1_lateral_maneuver.yaml", [], 8.0),
               "case1_8s_midpoint": ("case1_lateral_maneuver.yaml", MIDPOINT, 8.0),
               "case2_midpoint": ("case2_retrieval.yaml", MIDPOINT, 3.0),
               "case1n_midpoint": ("case1_lateral_maneuver.yaml", MIDPOINT + NOISY, 3.0)}

MEAS_FIELDS = ("t", "p", "q", "r", "fx", "fy", "fz", "phi", "theta", "tension_N", "phi_t", "theta_t")


# --------------------------------------------------------------------------- canonical digest
def _feed(h, x) -> None:
    """Type-insensitive, value-exact serialisation (float vs np.float64 vs 0-d array alike)."""
    if is_dataclass(x):
        h.update(type(x).__name__.encode())
        for f in fields(x):
            h.update(f.name.encode())
            _feed(h, getattr(x, f.name))
    elif isinstance(x, dict):
        h.update(b"{")
        for k in x:                      # insertion order is part of the contract (status topic)
            h.update(str(k).encode())
            _feed(h, x[k])
        h.update(b"}")
    elif isinstance(x, str):
        h.update(b"s" + x.encode())
    elif isinstance(x, (bool, np.bool_)):
        h.update(b"b1" if x else b"b0")
    elif isinstance(x, (int, np.integer)):
        h.update(b"i" + str(int(x)).encode())
    elif isinstance(x, (float, np.floating)):
        h.update(b"f" + struct.pack("<d", float(x)))
    elif x is None:
        h.update(b"N")
    else:                                # arrays, tuples, lists of numbers
        a = np.asarray(x, dtype=float)
        h.update(b"a" + str(a.shape).encode() + a.tobytes())


def _status_vector(st: dict) -> tuple[np.ndarray, str]:
    keys = "|".join(f"{k}:{'s' if isinstance(v, str) else 'f'}" for k, v in st.items())
    num = np.array([float(v) if not isinstance(v, str) else math.nan for v in st.values()])
    strs = "|".join(str(v) for v in st.values() if isinstance(v, str))
    return num, keys + "#" + strs


# --------------------------------------------------------------------------- the run
def run(scenario: str, overrides: list[str], duration: float, digest_only: bool = False):
    """Drive ClosedLoop the way headless.py does (observe, sense, control, advance)."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    cfg = load_scenario(str(ROOT / "config" / "scenarios" / scenario), overrides)
    loop = ClosedLoop(cfg, 11)
    n_ticks = int(round(duration * loop.rate))
    h = hashlib.sha256()
    cmd_l, meas_l, tb_l, veh_l, tn_l, st_l, st_keys = [], [], [], [], [], [], []
    for _ in range(n_ticks):
        k = loop.k
        y = loop.plant.y
        n = loop.plant.n
        veh = np.concatenate([y[0:3], y[3 * n:3 * n + 3], y[6 * n:6 * n + 13]])
        out = loop.observe()
        meas = loop.sense(out)
        cmd, status = loop.control(meas)
        full = loop.autopilot.status().as_flat_dict()     # the status, asked for on every tick
        if status is not None:
            assert status == full or (status.keys() == full.keys() and all(
                a == b or (a != a and b != b) for a, b in zip(status.values(), full.values())))
        for x in (out, meas, cmd, full):
            _feed(h, x)
        if digest_only:
            loop.advance(cmd)
            continue
        cmd_l.append(np.asarray(cmd, float).copy())
        meas_l.append([float(getattr(meas, f)) for f in MEAS_FIELDS])
        tb_l.append(np.asarray(meas.tension_body_N, float).copy())
        veh_l.append(veh)
        tn_l.append([loop.plant.t, float(n)])
        if k % 10 == 0:
            num, keys = _status_vector(full)
            st_l.append(num)
            st_keys.append(keys)
        loop.advance(cmd)
    _feed(h, loop.plant.y)
    if digest_only:
        return {"digest": np.array(h.hexdigest())}
    width = max(len(s) for s in st_l)
    st = np.full((len(st_l), width), np.inf)               # rows padded with +inf (key set may change)
    for i, s in enumerate(st_l):
        st[i, :len(s)] = s
    return {
        "cmd": np.array(cmd_l), "meas": np.array(meas_l), "tension_body": np.array(tb_l),
        "veh": np.array(veh_l), "t_n": np.array(tn_l), "status": st,
        "status_keys": np.array(st_keys), "y_final": loop.plant.y.copy(),
        "digest": np.array(h.hexdigest()),
    }


def _generate() -> dict:
    data = {}
    for name, (sc, ov, dur) in RUNS.items():
        for key, val in run(sc, ov, dur).items():
            data[f"{name}/{key}"] = val
    for name, (sc, ov, dur) in DIGEST_RUNS.items():
        data[f"{name}/digest"] = run(sc, ov, dur, digest_only=True)["digest"]
    return data


FINGERPRINT = DATA.with_suffix(".fingerprint.json")


def machine_fingerprint() -> dict:
    """What decides the last bit of numpy's SIMD/BLAS kernels on this machine."""
    import platform
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
        cpu = sorted(k for k, v in feats.items() if v)
    except ImportError:  # pragma: no cover
        cpu = []
    return {"machine": platform.machine(), "numpy": np.__version__, "cpu_features": cpu}


def same_machine_kind() -> bool:
    import json
    if not FINGERPRINT.exists():
        return False
    return json.loads(FINGERPRINT.read_text()) == machine_fingerprint()


@pytest.fixture(scope="module")
def reference():
    assert DATA.exists(), f"{DATA} missing: regenerate with python {__file__} --regen"
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


def _assert_same(name, got, ref):
    exact = same_machine_kind()
    for key, want in ((k.split("/", 1)[1], v) for k, v in ref.items() if k.startswith(name + "/")):
        if key == "digest":
            continue
        g = got[key]
        assert g.shape == want.shape, f"{name}/{key}: shape {g.shape} != {want.shape}"
        if g.dtype.kind == "f" and not exact:
            # another CPU/numpy build: SIMD/BLAS kernels may round the last bit differently;
            # the run must still be the same run to 1e-9 relative
            np.testing.assert_allclose(g, want, rtol=1e-9, atol=1e-12, equal_nan=True,
                                       err_msg=f"{name}/{key} differs beyond round-off (other machine kind)")
            continue
        if g.dtype.kind == "f":
            # bit for bit: equal values and equal NaN positions; -0.0 vs 0.0 caught via tobytes
            same = np.array_equal(g, want, equal_nan=True) and g.tobytes() == want.tobytes()
            if not same:
                bad = np.argwhere(~((g == want) | (np.isnan(g) & np.isnan(want))))
                first = tuple(bad[0]) if len(bad) else "sign of zero"
                assert False, (f"{name}/{key}: {len(bad)} entries differ; first at {first}: "
                               f"{g[first] if len(bad) else ''!r} vs {want[first] if len(bad) else ''!r}")
        else:
            assert np.array_equal(g, want), f"{name}/{key} differs"
    if not exact:
        return
    assert str(got["digest"]) == str(ref[name + "/digest"]), \
        f"{name}: full-output digest differs (a PlantOutputs/Measurements/status field not in the arrays)"


_FRESH: dict = {}


def fresh(name: str) -> dict:
    """The run of RUNS[name] made by this code, once per test process."""
    if name not in _FRESH:
        _FRESH[name] = run(*RUNS[name])
    return _FRESH[name]


@pytest.mark.parametrize("name", list(RUNS))
def test_closed_loop_reproduces_reference_bit_for_bit(reference, name):
    got = fresh(name)
    _assert_same(name, got, reference)
    # the run actually exercised something (guards against a reference of zeros)
    assert np.any(got["cmd"] != got["cmd"][0])
    assert np.ptp(got["meas"][:, 4]) > 0.0


# The coverage claims of the module docstring, on the runs this code makes (not on the stored
# file: a reference that once covered a branch says nothing about the code under test).
def test_case2_run_covers_mass_merges():
    n = fresh("case2")["t_n"][:, 1]
    assert n[0] == 10 and n.min() < n.max()      # retrieval removed masses inside the 3 s
    assert np.all(np.diff(n) <= 0)               # only merges while reeling in


def test_noisy_run_covers_saturation_and_noise():
    got = fresh("case1n")
    names = [k.split(":")[0] for k in str(got["status_keys"][0]).split("#")[0].split("|")]
    sat = got["status"][:, [names.index(f"saturated_{ax}") for ax in ("roll", "pitch", "yaw")]]
    assert np.any(sat[:, 1] != 0.0) and np.any(sat[:, 2] != 0.0)   # pitch and yaw reach their limits
    # the tight limits hold: |command| <= limit on every tick
    assert np.all(np.abs(got["cmd"]) <= np.array([0.01, 0.005, 0.015]) + 1e-15)
    assert not np.array_equal(got["meas"], fresh("case1")["meas"])


@pytest.mark.parametrize("name", list(DIGEST_RUNS))
def test_closed_loop_long_run_digest(reference, name):
    if not same_machine_kind():
        pytest.skip("bit-exact digest recorded on another CPU/numpy build (see machine_fingerprint)")
    sc, ov, dur = DIGEST_RUNS[name]
    assert str(run(sc, ov, dur, digest_only=True)["digest"]) == str(reference[name + "/digest"])


def test_digest_detects_a_one_ulp_change():
    """The digest is value-exact: a 1-ulp change of one float changes it."""
    a, b = hashlib.sha256(), hashlib.sha256()
    _feed(a, {"x": 1.0, "v": np.array([0.1, 0.2])})
    _feed(b, {"x": 1.0, "v": np.array([0.1, np.nextafter(0.2, 1.0)])})
    assert a.hexdigest() != b.hexdigest()
    c = hashlib.sha256()
    _feed(c, {"x": np.float64(1.0), "v": (0.1, 0.2)})      # types alone do not matter
    assert a.hexdigest() == c.hexdigest()


if __name__ == "__main__":
    if "--regen" not in sys.argv:
        print(__doc__)
        sys.exit(2)
    os.makedirs(DATA.parent, exist_ok=True)
    d = _generate()
    np.savez_compressed(DATA, **d)
    import json
    FINGERPRINT.write_text(json.dumps(machine_fingerprint(), indent=1))
    print(f"wrote {DATA} ({DATA.stat().st_size} bytes, {len(d)} arrays)")


def test_control_builds_status_on_the_10hz_ticks_only():
    """ClosedLoop.control: status dict where /tow/autopilot/status is due (k % 10 at 100 Hz,
    headless.py's division), None elsewhere; with_status=True and tick() always give it."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    loop = ClosedLoop(load_scenario(str(ROOT / "config" / "scenarios" / "case1_lateral_maneuver.yaml")), 1)
    assert loop.status_every == 10
    got = []
    for _ in range(25):
        out = loop.observe()
        meas = loop.sense(out)
        cmd, status = loop.control(meas)
        got.append(status is not None)
        loop.advance(cmd)
    assert got == [k % 10 == 0 for k in range(25)]
    out = loop.observe()
    _cmd, status = loop.control(loop.sense(out), with_status=True)
    assert status is not None and status["t"] == 0.25 and "mode" in status
    loop2 = ClosedLoop(load_scenario(str(ROOT / "config" / "scenarios" / "case1_lateral_maneuver.yaml")), 1)
    assert all(loop2.tick().status is not None for _ in range(3))
