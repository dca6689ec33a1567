"""The plant node's loop parts without DDS (tow_sim.plantloop): the command gate (validation,
clamping, reasons, held command, failsafe), the lockstep wait, the real-time pacer and the
recorder back-pressure, driven with fake clocks and fake spins."""
import numpy as np
import pytest

from tow_sim.plantloop import CommandGate, LockstepWait, RealtimePacer, RecorderBackpressure

LIM = (0.1, 0.2, 0.3)
TRIM = np.array([0.01, -0.02, 0.0])
NS = 10_000_000          # one tick at 100 Hz


def gate(failsafe="hold", lockstep=True):
    reports = []
    g = CommandGate(LIM, TRIM, failsafe, lockstep, 100.0,
                    report=lambda level, msg, values: reports.append((level, msg, values)))
    return g, reports


def test_a_valid_command_is_the_ticks_command():
    g, rep = gate()
    g.begin_tick(3 * NS)
    g.offer(3 * NS, np.array([0.05, 0.0, -0.1]))
    cmd, outcome = g.lockstep_command()
    assert outcome == "ok" and cmd.tolist() == [0.05, 0.0, -0.1] and rep == []
    assert g.counts()["rejected_total"] == 0 and g.counts()["failsafe_ticks"] == 0


def test_out_of_range_is_clamped_and_reported_once_per_ten_ticks():
    g, rep = gate()
    for k in range(12):
        g.begin_tick(k * NS)
        g.offer(k * NS, np.array([0.5, -0.5, 0.0]))
        assert g.lockstep_command()[0].tolist() == [0.1, -0.2, 0.0]
    assert g.clamped == 12 and g.counts()["out_of_range"] == 12
    assert [v["tick"] for _l, _m, v in rep] == [0, 10] and all(v["reason"] == "out_of_range" for *_x, v in rep)


def test_stamps_past_and_future_are_rejected_in_lockstep():
    g, rep = gate()
    g.begin_tick(5 * NS)
    g.offer(6 * NS, np.zeros(3))                    # future
    g.offer(4 * NS, np.zeros(3))                    # past
    assert not g.answered and g.cmd is None
    g.offer(5 * NS, np.array([0.01, 0.0, 0.0]))     # the answer
    g.offer(5 * NS, np.array([0.02, 0.0, 0.0]))     # a second answer: past, the first decides
    assert g.cmd.tolist() == [0.01, 0.0, 0.0]
    c = g.counts()
    assert c["rejected"]["bad_stamp"] == 3 and c["rejected"]["bad_stamp_future"] == 1
    assert c["rejected"]["bad_stamp_past"] == 2 and c["rejected_total"] == 3


def test_a_rejected_answer_applies_the_held_command_not_the_failsafe():
    g, _ = gate(failsafe="neutral")
    g.begin_tick(0)
    g.reject("non_finite", "NaN in position", stamp_ns=0)
    assert g.answered
    cmd, outcome = g.lockstep_command()
    assert outcome == "held" and cmd.tolist() == TRIM.tolist()      # trim before the first valid
    g.begin_tick(NS)
    g.offer(NS, np.array([0.03, 0.0, 0.0]))
    g.lockstep_command()
    g.begin_tick(2 * NS)
    g.reject("bad_names", "x", stamp_ns=2 * NS)
    assert g.lockstep_command() == (pytest.approx(np.array([0.03, 0.0, 0.0])), "held")
    c = g.counts()
    assert c["held_ticks"] == 2 and c["rejected"]["non_finite"] == 1 and c["rejected"]["bad_names"] == 1
    assert c["failsafe_ticks"] == 0 and c["lockstep_timeouts"] == 0


def test_a_rejected_command_of_another_tick_is_no_answer():
    g, _ = gate()
    g.begin_tick(4 * NS)
    g.reject("bad_length", "2 positions", stamp_ns=3 * NS)
    g.reject("bad_length", "no header", stamp_ns=None)
    assert not g.answered


@pytest.mark.parametrize("failsafe,expect", [("neutral", [0.0, 0.0, 0.0]), ("hold", [0.04, 0.0, 0.0])])
def test_nothing_in_time_is_a_timeout_with_the_failsafe(failsafe, expect):
    g, _ = gate(failsafe=failsafe)
    g.begin_tick(0)
    g.offer(0, np.array([0.04, 0.0, 0.0]))
    g.lockstep_command()
    g.begin_tick(NS)
    cmd, outcome = g.lockstep_command()
    assert outcome == "failsafe" and cmd.tolist() == expect
    c = g.counts()
    assert c["lockstep_timeouts"] == 1 and c["missing"] == 1 and c["failsafe_ticks"] == 1


def _faults(*specs):
    from tow_sim.core.faults import FaultConfig, parse_fault_option
    return [FaultConfig(**parse_fault_option(t)) for t in specs]


def test_silence_explainer_names_the_command_path_faults_that_cover_a_tick():
    """Link drop/delay on the command path (the command, the sensor topics, the truth the
    sensors node senses; /clock without sensors) inside their windows, a node.autopilot kill
    from its tick on; a duplicate, a fault off the path or outside its window explains nothing."""
    from tow_sim.core.faults import SilenceExplainer, command_path_topics
    assert "/tow/autopilot/surface_cmd" in command_path_topics(True)
    assert "/tow/sensors/imu" in command_path_topics(True) and "/tow/target/odom" in command_path_topics(True)
    assert "/clock" not in command_path_topics(True) and "/clock" in command_path_topics(False)
    assert "/tow/autopilot/command" not in command_path_topics(True)
    f = _faults("id=d,target=link./tow/autopilot/surface_cmd,kind=drop,probability=0.5,start_s=0.2,end_s=0.3",
                "id=dup,target=link./tow/autopilot/surface_cmd,kind=duplicate,start_s=0.4,end_s=0.5",
                "id=st,target=link./tow/autopilot/status,kind=drop,probability=1,start_s=0.4,end_s=0.5",
                "id=imu,target=link./tow/sensors/imu,kind=delay,ticks=3,start_s=0.6,end_s=0.61",
                "id=k,target=node.autopilot,kind=kill,start_s=0.9",
                "id=tdrop,target=sensors.tension,kind=dropout,start_s=0.7,end_s=0.72",
                "id=tbias,target=sensors.tension,kind=bias,value=1,start_s=0.8,end_s=0.85")
    ex = SilenceExplainer(f, 100.0, sensors=True)
    got = {k: ex(k) for k in range(100)}
    assert {k for k, v in got.items() if v == "d"} == set(range(20, 30))
    assert got[60] == "imu" and got[61] is None
    assert {k for k, v in got.items() if v == "k"} == set(range(90, 100))
    assert got[70] == got[71] == "tdrop" and got[72] is None
    assert all(got[k] is None for k in (0, 19, 30, 40, 45, 49, 80, 84, 89))
    assert not SilenceExplainer(_faults("id=st,target=link./tow/autopilot/status,kind=drop,"
                                        "probability=1,start_s=0.4"), 100.0, True)


def test_a_timeout_nothing_explains_is_a_silent_flight_computer():
    from tow_sim.core.faults import SilenceExplainer
    ex = SilenceExplainer(_faults("id=d,target=link./tow/autopilot/surface_cmd,kind=drop,probability=1,"
                                  "start_s=0.02,end_s=0.04"), 100.0, True)
    g = CommandGate(LIM, TRIM, "hold", True, 100.0, explain=ex)
    for k in (2, 3):                       # inside the drop's window: the fault, counted apart
        g.begin_tick(k * NS)
        assert g.lockstep_command()[1] == "failsafe"
    assert g.silent is None and g.counts()["lockstep_timeouts_faulted"] == 2
    for k in (5, 6):                       # outside it: the flight computer went silent
        g.begin_tick(k * NS)
        g.lockstep_command()
    c = g.counts()
    assert c["lockstep_timeouts"] == 4 and c["lockstep_timeouts_faulted"] == 2 and c["failsafe_ticks"] == 4
    assert c["silent"] == {"t_s": 0.05, "tick": 5}
    from tow_sim.runsummary import command_summary
    s = command_summary(c)
    assert s["lockstep_timeouts_faulted"] == 2 and s["flight_computer_silent"]["tick"] == 5
    assert command_summary(None)["flight_computer_silent"] is None


def test_realtime_takes_late_commands_as_the_newest_valid_one():
    g, _ = gate(failsafe="hold", lockstep=False)
    g.begin_tick(2 * NS)
    g.offer(1 * NS, np.array([0.02, 0.0, 0.0]))     # late: not this tick's, but the newest
    g.offer(0, np.array([0.09, 0.0, 0.0]))          # older still: not taken
    assert g.late == 2 and g.cmd is None
    assert g.realtime_command().tolist() == [0.02, 0.0, 0.0]
    assert g.counts()["missing"] == 1 and g.counts()["rejected_total"] == 0
    g.begin_tick(3 * NS)
    g.offer(3 * NS, np.array([0.05, 0.0, 0.0]))
    assert g.realtime_command().tolist() == [0.05, 0.0, 0.0]


def test_realtime_silence_is_nothing_for_the_timeout_unless_a_fault_explains_it():
    """Real time never waits, so a silent flight computer shows as ticks without a command: it
    is silent once nothing (valid, late, rejected or undecodable) came for silent_after_s
    (before its first command: silent_first_s); the ticks a scheduled fault explains restart
    the count."""
    from tow_sim.core.faults import SilenceExplainer
    ex = SilenceExplainer(_faults("id=d,target=link./tow/autopilot/surface_cmd,kind=drop,probability=1,"
                                  "start_s=0.10,end_s=0.30"), 100.0, True)
    def fresh():
        return CommandGate(LIM, TRIM, "hold", False, 100.0, explain=ex, silent_after_s=0.05,
                           silent_first_s=0.08)
    g = fresh()

    def tick(k, cmd=None, late=None, reject=False):
        g.begin_tick(k * NS)
        if cmd is not None:
            g.offer(k * NS, np.array(cmd))
        if late is not None:
            g.offer(late * NS, np.array([0.0, 0.0, 0.0]))
        if reject:
            g.reject("non_finite", "nan", k * NS)
        g.realtime_command()
        return g.silent
    assert [tick(k) for k in range(8)] == [None] * 8        # no first command yet: 8 ticks
    assert tick(8) == {"t_s": 0.08, "tick": 8}
    g = fresh()
    tick(0, cmd=[0.0, 0.0, 0.0])                           # heard at tick 0
    assert [tick(k) for k in range(1, 5)] == [None] * 4 and tick(5)["tick"] == 5   # 5 ticks after
    g.silent = None
    tick(6, late=5)                                        # a late command is heard too
    tick(8, reject=True)                                   # and a rejected one
    assert [tick(k) for k in (9, 10, 12, 20, 29)] == [None] * 5   # 10..29: the drop explains them
    assert [tick(k) for k in range(30, 34)] == [None] * 4 and tick(34)["tick"] == 34
    lock = CommandGate(LIM, TRIM, "hold", True, 100.0)      # lockstep: its own rule (timeouts)
    lock.begin_tick(0)
    lock.realtime_command()
    assert lock.silent is None


def test_the_gate_refuses_an_unknown_failsafe():
    with pytest.raises(ValueError, match="neutral or hold"):
        CommandGate(LIM, TRIM, "zero", True, 100.0)


class FakeClock:
    """Wall time that moves by ``step`` at every reading (a busy wait ends)."""

    def __init__(self, step=0.0):
        self.t = 0.0
        self.step = step

    def __call__(self):
        self.t += self.step
        return self.t


def test_lockstep_wait_notices_a_lost_flight_computer():
    clk = FakeClock()
    writers = {"n": 1}
    lost = []

    def spin(cond, timeout):
        clk.t += timeout                    # nothing arrives
        return cond()
    w = LockstepWait(spin, lambda: writers["n"], lambda: False, lost.append, clock=clk)
    assert w.wait(0, lambda gone: gone, 1.0, False) is False and w.had_writer and lost == []
    writers["n"] = 0                        # the writer goes away
    assert w.wait(1, lambda gone: gone, 1.0, False) is True and lost == [1]
    assert clk.t == pytest.approx(1.0 + 0.5) and w.wait_s == pytest.approx(1.5)


def test_realtime_pacer_waits_for_the_wall_time_and_counts_overruns():
    clk = FakeClock()

    def spin(cond, timeout):
        clk.t += timeout
        clk.step = 1e-6                      # then the busy wait: time moves as it is read
        return cond()
    p = RealtimePacer(0.01, spin, clock=clk)
    p.start(0.0)
    p.until_tick(0)
    assert p.jitter == [0.0]
    clk.t, clk.step = 0.004, 0.0
    p.compute_started()
    clk.t = 0.005                           # 1 ms of compute
    p.until_tick(1)                         # waits until 0.01
    assert 0.01 <= clk.t < 0.01 + 1e-5 and p.budget == pytest.approx(2 * 0.001 + 0.0003)
    assert 0.0 <= p.jitter[1] < 1e-5
    clk.step = 0.0
    p.collect(1)                            # until 0.02 - budget
    assert clk.t == pytest.approx(0.02 - p.budget, abs=1e-5)
    clk.t = 0.05                            # far behind tick 2 (0.02): an overrun
    p.until_tick(2)
    t = p.timing()
    assert p.overruns == 1 and t["overruns"] == 1 and t["jitter_ms_max"] == pytest.approx(30.0, abs=0.01)


def test_recorder_backpressure_waits_gives_up_and_stops():
    clk = FakeClock()
    state = {"arrive": 0}

    def spin(cond, timeout):
        clk.t += 0.1
        if state["arrive"]:
            bp.progress(state["arrive"])
        return cond()
    bp = RecorderBackpressure(20, 5.0, spin, clock=clk)
    assert not bp.behind(19) and bp.behind(20)
    assert bp.wait(10, lambda: False) == "ok" and bp.waits == 0
    state["arrive"] = 10
    assert bp.wait(25, lambda: False) == "ok" and bp.waits == 1 and bp.recorded == 10
    state["arrive"] = 0
    assert bp.wait(40, lambda: False) == "gave_up" and bp.gave_up == 1
    assert bp.wait(40, lambda: True) == "stopped" and bp.gave_up == 1
    assert bp.timing() == {"recorder_waits": 3, "recorder_wait_s": pytest.approx(0.3),
                           "recorder_gave_up": 1}
    assert not RecorderBackpressure(0, 5.0, spin).behind(10 ** 6)
