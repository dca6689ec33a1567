"""The compiled sensor-fault stage (tow_sim.core.faults.SensorFaults) against the per-fault
reference it replaced (issue 12, cost): random schedules of every sensor kind, axis and window
(overlapping, several faults per channel, tension along the force) on random channel values,
the same bits at every tick, including the noise streams, the stuck values and the delay
histories, and on deep copies (the nodes warm up on copies)."""
import copy
import math
import struct

import numpy as np
import pytest

from tow_sim.core.faults import (
    _NAN, _TENSION, CHANNELS, SENSOR_TARGETS, FaultConfig, FaultSchedule, SensorFaults, fault_rng,
)


class ReferenceSensorFaults:
    """The per-fault implementation (one closure per fault, each on a list of the channel's
    values): tow_sim.core.faults.SensorFaults before it was compiled (main at 93ac2e2)."""

    def __init__(self, faults, rate_hz: float, seed: int):
        self.sched = FaultSchedule(faults, rate_hz)
        self.rate = float(rate_hz)
        self.items = []          # (index, fault, channel, axis indices, topic key, rng)
        hist_len: dict[int, int] = {}
        for i, f in enumerate(self.sched.faults):
            if f.target not in SENSOR_TARGETS:
                continue
            ch_name, axes, topic = SENSOR_TARGETS[f.target]
            ch = CHANNELS.index(ch_name)
            idx = tuple(range(len(axes))) if f.axis is None else (axes.index(f.axis),)
            rng = fault_rng(seed, f.id) if f.kind == "noise" else None
            self.items.append([i, f, ch, idx, topic, rng, None])
            if f.kind == "delay":
                hist_len[ch] = max(hist_len.get(ch, 0), int(f.ticks) + 1)
        from collections import deque
        #: channel -> the last outputs (nominal, before the faults), for delay faults
        self.hist = [(ch, deque(maxlen=n)) for ch, n in sorted(hist_len.items())]
        hist = dict(self.hist)
        for it in self.items:
            # one function per fault and its mutable state (kept in self.items, so that a
            # deepcopy of this object copies the state: the nodes warm up on copies)
            if it[1].kind != "dropout":
                it[6] = self._closure(*it[:4], it[5], hist)
        self._act = []           # [(channel, [(function, state)])] of the active faults
        self._missing = ()
        self._built = None

    def __bool__(self):
        return bool(self.items)

    def _build(self, k: int) -> None:
        sched = self.sched
        by_ch: dict[int, list] = {}
        missing = []
        for i, f, ch, _idx, topic, _rng, fn_st in self.items:
            if not sched.active(i, k):
                continue
            if f.kind == "dropout":
                if topic not in missing:
                    missing.append(topic)
                continue
            by_ch.setdefault(ch, []).append(fn_st)
        self._act = sorted(by_ch.items())
        self._missing = tuple(missing)
        self._built = k

    def _closure(self, i, f, ch, idx, rng, hist):
        """(function(k, x, state), state) of one fault: the function captures constants only."""
        kind = f.kind
        t_on = self.sched.k_on[i] / self.rate
        rate = self.rate
        if kind in ("bias", "drift"):
            along = ch == _TENSION and f.axis is None       # a load-cell offset along the force
            val, drift = (f.value, 0.0) if kind == "bias" else (0.0, f.rate)

            def fn(k, x, st):
                off = val if drift == 0.0 else drift * (k / rate - t_on)
                if along:
                    mag = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
                    if mag > 0:
                        x[0] += off * x[0] / mag
                        x[1] += off * x[1] / mag
                        x[2] += off * x[2] / mag
                else:
                    for j in idx:
                        x[j] += off
            return fn, None
        if kind == "scale":
            fac = f.factor

            def fn(k, x, st):
                for j in idx:
                    x[j] *= fac
            return fn, None
        if kind == "stuck":
            def fn(k, x, st):
                if not st:
                    st.append(tuple(x))        # the value at the first active tick
                h = st[0]
                for j in idx:
                    x[j] = h[j]
            return fn, []
        if kind == "noise":
            sig, n = f.sigma, len(idx)

            def fn(k, x, st):               # st = [generator, block, position]
                buf, pos = st[1], st[2]
                if pos >= len(buf):           # normals drawn 256 samples at a time
                    buf = st[1] = (st[0].standard_normal((256, n)) * sig).tolist()
                    pos = 0
                st[2] = pos + 1
                for j, v in zip(idx, buf[pos]):
                    x[j] += v
            return fn, [rng, [], 0]
        if kind == "delay":
            back = int(f.ticks)

            def fn(k, x, st):               # st = [the channel's history]
                dq = st[0]
                old = dq[max(0, len(dq) - 1 - back)]
                for j in idx:
                    x[j] = old[j]
            return fn, [hist[ch]]

        def fn(k, x, st):                   # nan
            for j in idx:
                x[j] = _NAN
        return fn, None

    def apply(self, k: int, vals: list) -> tuple:
        for ch, dq in self.hist:            # the nominal outputs, for delay faults
            dq.append(vals[ch])
        if self._built is None or k in self.sched.change_ticks:
            self._build(k)
        for ch, fns in self._act:
            x = list(vals[ch])
            for fn, st in fns:
                fn(k, x, st)
            if ch == _TENSION:
                x[3] = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            vals[ch] = tuple(x)
        return self._missing


KIND_PARAMS = {"bias": {"value": 0.0}, "drift": {"rate": 0.0}, "scale": {"factor": 1.0}, "stuck": {},
               "noise": {"sigma": 0.0}, "dropout": {}, "delay": {"ticks": 1}, "nan": {}}


def _random_faults(rng, n):
    out = []
    for i in range(n):
        target = sorted(SENSOR_TARGETS)[rng.integers(len(SENSOR_TARGETS))]
        kind = sorted(KIND_PARAMS)[rng.integers(len(KIND_PARAMS))]
        p = dict(KIND_PARAMS[kind])
        for key in p:
            p[key] = (int(rng.integers(1, 6)) if key == "ticks" else
                      float(rng.choice([0.0, -0.0, 1.0, rng.normal(), 10 ** rng.uniform(-6, 2)])))
        p = {k: (abs(v) if k == "sigma" else v) for k, v in p.items()}
        axes = SENSOR_TARGETS[target][1]
        if kind != "dropout" and rng.random() < 0.6:
            p["axis"] = axes[rng.integers(len(axes))]
        start = int(rng.integers(0, 40)) / 100.0
        end = None if rng.random() < 0.3 else start + int(rng.integers(1, 40)) / 100.0
        f = FaultConfig(id=f"f{i}", target=target, kind=kind, start_s=start, end_s=end, **p)
        f.validate()
        out.append(f)
    return out


def _bits(vals):
    return [struct.pack(f"<{len(t)}d", *t) for t in vals]


@pytest.mark.parametrize("case", range(40))
def test_compiled_stage_equals_the_per_fault_reference(case):
    rng = np.random.default_rng(case)
    faults = _random_faults(rng, int(rng.integers(1, 12)))
    new, ref = SensorFaults(faults, 100.0, case), ReferenceSensorFaults(faults, 100.0, case)
    cp = None
    for k in range(100):
        vals = [tuple(rng.normal(size=n).tolist()) for n in (3, 3, 2, 3, 2)]
        T = vals[3]
        vals[3] = (*T, math.sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]))
        if k % 17 == 3:
            j = int(rng.integers(5))
            vals[j] = tuple(0.0 for _ in vals[j])            # a zero force: |F| = 0, no direction
            T = vals[3]
            vals[3] = (*T[:3], math.sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]))
        a, b = list(vals), list(vals)
        ma, mb = new.apply(k, a), ref.apply(k, b)
        assert ma == mb, (k, [f.id for f in faults])
        assert _bits(a) == _bits(b), (k, new.fn.source)
        if k == 50:
            cp = copy.deepcopy(new), copy.deepcopy(ref)
    # a copy taken mid-run goes on like the original from there
    rng2 = np.random.default_rng(1000 + case)
    for k in range(51, 80):
        vals = [tuple(rng2.normal(size=n).tolist()) for n in (3, 3, 2, 4, 2)]
        a, b = list(vals), list(vals)
        assert cp[0].apply(k, a) == cp[1].apply(k, b)
        assert _bits(a) == _bits(b)


def test_every_kind_is_covered_by_the_random_schedules():
    seen = set()
    for case in range(40):
        rng = np.random.default_rng(case)
        seen |= {(f.target, f.kind) for f in _random_faults(rng, int(rng.integers(1, 12)))}
    assert {k for _t, k in seen} == set(KIND_PARAMS)
    assert {t for t, k in seen if k == "bias"} >= {"sensors.tension"}


def test_recorded_fault_statuses_are_the_encoder_bytes():
    """Recorder.faults encodes the statuses once per distinct set and prefixes the stamp: the
    same bytes as fastcdr.diagnostic_array_cdr at every stamp."""
    from tow_msgs_py import fastcdr as X
    from tow_msgs_py import topics as TP
    from tow_sim.recording import Recorder

    faults = _random_faults(np.random.default_rng(7), 6)
    sched = FaultSchedule(faults, 100.0)
    rec = Recorder.__new__(Recorder)
    Recorder.__init__(rec, type("W", (), {"write_raw_many": None})())
    got = []
    rec._write = lambda items, t_ns: got.extend(items)
    for k in (0, 1, 5, 40, 41, 99, 100, 12345678, 2 ** 31 * 100 - 1):
        t_ns = k * 10_000_000 + (k % 7)
        st = sched.statuses(min(k, 99))
        rec.faults(st, t_ns)
        assert got[-1] == (TP.FAULTS, X.diagnostic_array_cdr(t_ns, st))
    assert 1 < len(rec._fault_bodies) < 9


def test_faulted_surface_command_equals_the_array_reference():
    """PlantFaults.command on Python floats gives the values of the per-element float64
    reference (bias clipped to the limit, hardover, stuck at a position)."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    fl = ["id=a,target=actuators.aileron,kind=bias,value=0.03,start_s=0.0",
          "id=e,target=actuators.elevator,kind=hardover,direction=-1,start_s=0.0",
          "id=r,target=actuators.rudder,kind=stuck,position_rad=0.01,start_s=0.0",
          "id=r2,target=actuators.rudder,kind=bias,value=-0.002,start_s=0.0"]
    loop = ClosedLoop(load_scenario("config/scenarios/case1_lateral_maneuver.yaml", ["sim.duration_s=0.1"], fl))
    pf = loop.plant_faults
    loop.observe()
    rng = np.random.default_rng(3)
    for _ in range(50):
        cmd = rng.normal(scale=0.05, size=3)
        ref = np.array(cmd, dtype=float)
        for _i, f, s, hold in [it for it in pf.act if it[1].kind != "effectiveness"]:
            if f.kind == "bias":
                ref[s] = max(-pf.lims[s], min(pf.lims[s], float(ref[s]) + f.value))
            elif f.kind == "hardover":
                ref[s] = f.direction * pf.lims[s]
            else:
                ref[s] = hold
        got = pf.command(0, cmd)
        assert all(x.__class__ is float for x in got) and np.array(got).tobytes() == ref.tobytes()
    # a non-finite command is not hidden by a clipping bias (np.clip keeps a NaN): the plant
    # refuses it, as without the fault
    got = pf.command(0, np.array([math.nan, 0.0, math.inf]))
    assert math.isnan(got[0])
    with pytest.raises(ValueError, match="3 finite numbers"):
        loop.plant.set_command(got)


@pytest.mark.parametrize("case", range(40))
def test_the_measurements_end_equals_the_tuples_end(case):
    """Sensors.sample takes the Measurements straight from the compiled stage (its ``meas`` end):
    the same bits as the five tuples of the same body (``fn``, checked above against the
    reference) with a dropped-out topic's values NaN (sensors._dropped), its ``missing``."""
    from tow_sim.core.sensors import _dropped
    frng = np.random.default_rng(500 + case)
    faults = _random_faults(frng, int(frng.integers(1, 12)))
    # two objects of the same schedule and seed, one driven by each end
    rng = np.random.default_rng(900 + case)
    x, y = SensorFaults(faults, 100.0, case), SensorFaults(faults, 100.0, case)
    for k in range(100):
        vals = [tuple(rng.normal(size=n).tolist()) for n in (3, 3, 2, 3, 2)]
        T = vals[3]
        vals[3] = (*T, math.sqrt(T[0] * T[0] + T[1] * T[1] + T[2] * T[2]))
        tv = list(vals)
        miss = x.apply(k, tv)
        w, f, v, T4, an = _dropped(miss, *tv) if miss else tv
        if y.fn is None or k in y.rebuild_ticks:
            y.build(k)
        m = y.meas(k, 0.5, *vals, y.state, y.hist)
        want = [*w, *f, *v, *T4[:3], T4[3], *an]
        got = [m.p, m.q, m.r, m.fx, m.fy, m.fz, m.phi, m.theta, *m.tension_body_N.tolist(),
               m.tension_N, m.phi_t, m.theta_t]
        assert struct.pack("<14d", *got) == struct.pack("<14d", *want), (k, y.fn.source)
        assert m.missing == miss and m.tension_body_N.dtype == np.float64


@pytest.mark.parametrize("first", [
    # a command fault active from tick 0 that ends at tick 1: the span [0, 1) has its own stage
    ["id=h,target=actuators.rudder,kind=bias,value=0.001,start_s=0.0,end_s=0.01"],
    # nothing at tick 0, a fault from tick 1: tick 0's status set (all scheduled) is its own
    ["id=g,target=sensors.tension,kind=scale,factor=1.1,start_s=0.01"]])
def test_every_stage_and_status_set_is_built_at_setup_not_in_the_tick_loop(monkeypatch, first):
    """The compiled sensor stages, the command stages and the /tow/faults status sets of every
    span between fault changes are made when the loop is constructed (setup): a headless run
    compiles nothing and builds no status set once ticking (no ~0.3 ms compile inside a real-time
    tick at a fault's start), and the run's faults still act (the surfaces and the sensors differ
    from the fault-free run inside the windows, the statuses change at the window edges)."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core import faults as FM
    from tow_sim.core.config import load_scenario
    fl = ["id=b,target=sensors.imu.gyro,kind=bias,axis=p,value=0.01,start_s=0.1,end_s=0.2",
          "id=d,target=sensors.cable_angle,kind=delay,ticks=2,start_s=0.15",
          "id=n,target=sensors.imu.accel,kind=noise,sigma=0.1,start_s=0.05,end_s=0.25",
          "id=a,target=actuators.aileron,kind=bias,value=0.01,start_s=0.1,end_s=0.2",
          "id=e,target=actuators.elevator,kind=hardover,direction=1,start_s=0.2"]
    cfg = load_scenario("config/scenarios/case1_lateral_maneuver.yaml", ["sim.duration_s=0.3"], fl + first)
    loop = ClosedLoop(cfg)
    calls = []
    for cls, name in ((FM.SensorFaults, "_compile"), (FM.PlantFaults, "_compile_command")):
        monkeypatch.setattr(cls, name, lambda *a, _n=name, **k: calls.append(_n))
    n_sets = len(loop.faults._status_lists)
    assert n_sets == len(loop.faults.status_sets()) >= 4       # phases at 0, 0.05, 0.1, 0.15, 0.2, 0.25
    seen, cmds = [], []
    while not loop.done():
        out = loop.observe()
        meas = loop.sense(out)
        cmd, _ = loop.control(meas)
        st = loop.fault_statuses()
        if st is not None:
            seen.append(tuple(s["level"] for s in st)[:5])
        loop.advance(cmd)
        cmds.append(loop.plant.cmd.copy())
    assert calls == [] and len(loop.faults._status_lists) == n_sets
    # the faults acted: the aileron bias inside its window, the elevator at its limit after 0.2 s
    lim = loop.plant_faults.lims[1]
    assert cmds[25][1] == lim and cmds[5][1] != lim
    # statuses in list order b, d, n, a, e: all but e active in [0.15, 0.2), d and e at the end
    assert ("WARN", "WARN", "WARN", "WARN", "OK") in seen and seen[-1] == ("OK", "WARN", "OK", "OK", "WARN")


def test_a_deep_copy_of_the_loop_shares_the_status_sets_and_keeps_its_own_state():
    """The plant node warms up on a deep copy of its ClosedLoop: the status sets built at setup
    (read-only) copy by reference, the copy's schedule notes its own last tick."""
    from tow_sim.closedloop import ClosedLoop
    from tow_sim.core.config import load_scenario
    fl = ["id=b,target=sensors.imu.gyro,kind=bias,axis=p,value=0.01,start_s=0.1"]
    loop = ClosedLoop(load_scenario("config/scenarios/case1_lateral_maneuver.yaml", ["sim.duration_s=0.3"], fl))
    c = copy.deepcopy(loop)
    assert c.faults is not loop.faults and c.faults.statuses(20) is loop.faults.statuses(20)
    c.faults.note(7)
    assert loop.faults.last_tick is None and c.faults.last_tick == 7
    assert c.faults._status_lists is not loop.faults._status_lists
    # deepcopy's memo: two references to one schedule stay one copy
    a, b = copy.deepcopy([loop.faults, loop.faults])
    assert a is b and a is not loop.faults and a.statuses(20) is loop.faults.statuses(20)
