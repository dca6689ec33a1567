"""Cross-field checks of the plant scenario schema (tow_sim.core.config ``validate``) and the
loader's section building (--fault entries, owned sections, criteria, trim-table paths).

Each check is tried on both sides of its boundary (the value that must fail names the file or
--set, the key and the value; the limit value itself is accepted where the schema says so),
through the loader as a user meets it.  Written for issue 15's mutation run of
tow_sim/core/config.py (docs/testing.md)."""
from __future__ import annotations

import os

import pytest

from tow_runtime.config import ConfigError
from tow_sim.core.config import (CableConfig, FlowConfig, ReelConfig, TugManeuverConfig, add_fault_options,
                                 duration_overridden, load_scenario)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
FREE = os.path.join(ROOT, "config", "scenarios", "free_flight_base.yaml")


def err(*overrides, path=BASE, faults=None) -> str:
    with pytest.raises(ConfigError) as ei:
        load_scenario(path, list(overrides), faults)
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def ok(*overrides, path=BASE, faults=None):
    return load_scenario(path, list(overrides), faults)


def man(*items) -> str:
    return "tug.maneuvers=[" + ", ".join("{" + ", ".join(f"{k}: {v}" for k, v in it.items()) + "}" for it in items) + "]"


# --------------------------------------------------------------------------- tug maneuvers
@pytest.mark.parametrize("extra, text", [
    ({}, "turn_rate_dps: a turn needs exactly one of turn_rate_dps or bank_deg"),
    ({"turn_rate_dps": 2.0, "bank_deg": 10.0}, "turn_rate_dps: a turn needs exactly one of turn_rate_dps or bank_deg")])
def test_a_turn_needs_exactly_one_of_rate_and_bank(extra, text):
    msg = err(man(dict(t_start_s=1.0, kind="turn", transition_s=2.0, **extra)))
    assert msg.endswith("tug.maneuvers[0]." + text), msg


@pytest.mark.parametrize("extra", [{"turn_rate_dps": 2.0}, {"bank_deg": -20.0}])
def test_a_turn_with_one_of_rate_and_bank_loads(extra):
    cfg = ok(man(dict(t_start_s=1.0, kind="turn", transition_s=2.0, **extra)))
    (m,) = cfg.tug.maneuvers
    assert m.kind == "turn" and (m.turn_rate_dps, m.bank_deg) == (extra.get("turn_rate_dps"), extra.get("bank_deg"))


@pytest.mark.parametrize("kind", ["level", "climb"])
@pytest.mark.parametrize("extra", [{"turn_rate_dps": 2.0}, {"bank_deg": 10.0}])
def test_level_and_climb_take_no_turn_parameters(kind, extra):
    msg = err(man(dict(t_start_s=1.0, kind=kind, transition_s=2.0, climb_angle_deg=3.0, **extra)))
    assert msg.endswith(f"tug.maneuvers[0].kind: '{kind}' takes neither turn_rate_dps nor bank_deg ('{kind}')"), msg


def test_a_climb_needs_a_climb_angle_any_kind_may_have_one():
    msg = err(man(dict(t_start_s=1.0, kind="climb", transition_s=2.0)))
    assert msg.endswith("tug.maneuvers[0].climb_angle_deg: kind=climb needs a non-zero climb_angle_deg (0.0)"), msg
    assert ok(man(dict(t_start_s=1.0, kind="climb", transition_s=2.0, climb_angle_deg=-2.0))).tug.maneuvers[0].climb_angle_deg == -2.0
    assert ok(man(dict(t_start_s=1.0, kind="level", transition_s=2.0, climb_angle_deg=2.0))).tug.maneuvers[0].climb_angle_deg == 2.0
    TugManeuverConfig(t_start_s=0.0, kind="level", transition_s=1.0).validate()


def test_maneuvers_start_after_the_previous_transition_ended():
    a = dict(t_start_s=0.0, kind="turn", turn_rate_dps=2.0, transition_s=2.0)    # t = 0 is allowed first
    b = dict(t_start_s=2.0, kind="level", transition_s=1.5)                      # exactly at a's end: allowed
    c = dict(t_start_s=3.5, kind="climb", climb_angle_deg=2.0, transition_s=1.0)  # exactly at b's end
    cfg = ok(man(a, b, c))
    assert [m.t_start_s for m in cfg.tug.maneuvers] == [0.0, 2.0, 3.5]
    msg = err(man(a, b, dict(c, t_start_s=3.4)))                                  # 3.4 < 2.0 + 1.5
    assert msg.endswith("tug.maneuvers[2].t_start_s: maneuvers must start after the previous transition ended (3.4)"), msg
    msg = err(man(a, dict(b, t_start_s=1.9)))
    assert "tug.maneuvers[1].t_start_s" in msg and msg.endswith("(1.9)"), msg


# --------------------------------------------------------------------------- flow, cable, vehicle
def test_the_wake_needs_a_core_radius():
    msg = err("flow.model=wake")
    assert msg.endswith("flow.wake_core_radius_m: required for model=wake (None)"), msg
    assert ok("flow.model=wake", "flow.wake_core_radius_m=0.3").flow.wake_core_radius_m == 0.3
    FlowConfig(model="uniform", wind_ned_mps=(0.0, 0.0, 0.0)).validate()     # uniform flow: no radius needed


@pytest.mark.parametrize("given", [[], ["cable.crossflow_cd=1.1"], ["cable.tangential_picf=0.03"]])
def test_constant_cable_drag_needs_both_coefficients(given):
    msg = err("cable.drag_model=constant", *given)
    assert msg.endswith("cable.crossflow_cd: drag_model=constant needs crossflow_cd and tangential_picf (None)"), msg


def test_constant_cable_drag_with_both_coefficients_and_the_paper_model_without():
    cfg = ok("cable.drag_model=constant", "cable.crossflow_cd=1.1", "cable.tangential_picf=0.03")
    assert (cfg.cable.crossflow_cd, cfg.cable.tangential_picf) == (1.1, 0.03)
    CableConfig(diameter_m=0.007, mass_per_length_kg_per_m=0.06, length_m=50.0, n_segments=5,
                drag_model="paper_mach", drag_lumping="paper").validate()


def test_wake_strips_need_the_wing_span():
    msg = err("vehicle.wake_strip_points=2")
    assert msg.endswith("vehicle.wing_span_m: required for wake_strip_points = 2 (None)"), msg
    assert ok("vehicle.wake_strip_points=2", "vehicle.wing_span_m=0.6").vehicle.wake_strip_points == 2
    assert ok("vehicle.wake_strip_points=1").vehicle.wing_span_m is None


# --------------------------------------------------------------------------- reel
def test_reel_bounds_order_the_equal_bounds_are_a_fixed_length():
    msg = err("reel.min_length_m=60", "reel.max_length_m=40")
    assert msg.endswith("reel.max_length_m: must be >= min_length_m = 60.0 m (got max_length_m = 40.0 m)"), msg
    ReelConfig(profile="hold", min_length_m=50.0, max_length_m=50.0).validate()
    assert ok("reel.min_length_m=50", "reel.max_length_m=50").reel.max_length_m == 50.0


RAMP = ["reel.profile=ramp", "reel.rate_max_mps=1.0"]


@pytest.mark.parametrize("t1, t2, t3, good", [
    (0.5, 2.0, 3.0, True), (2.0, 2.0, 3.0, True),       # ramp_s == ramp_down_start_s: no constant-rate part
    (0.0, 2.0, 3.0, False), (2.5, 2.0, 3.0, False), (0.5, 3.0, 3.0, False), (0.5, 3.5, 3.0, False)])
def test_ramp_profile_times_are_ordered(t1, t2, t3, good):
    sets = RAMP + [f"reel.ramp_s={t1}", f"reel.ramp_down_start_s={t2}", f"reel.end_s={t3}"]
    if good:
        assert ok(*sets).reel.end_s == t3
    else:
        msg = err(*sets)
        assert msg.endswith(f"reel.ramp_s: ramp needs 0 < ramp_s <= ramp_down_start_s < end_s ({t1}, {t2}, {t3})"), msg


def test_constant_rate_needs_an_end():
    msg = err("reel.profile=constant_rate", "reel.rate_max_mps=1.0")
    assert msg.endswith("reel.end_s: constant_rate needs end_s > 0 (0.0)"), msg
    assert ok("reel.profile=constant_rate", "reel.rate_max_mps=1.0", "reel.end_s=0.5").reel.end_s == 0.5


def test_reel_profile_may_reach_its_bounds_exactly_not_beyond():
    """50 m of cable: -4.75 m/s for 10 s ends at 2.5 m, +15 m/s for 10 s at 200 m (exact in binary)."""
    cr = ["reel.profile=constant_rate", "reel.end_s=10", "sim.duration_s=20"]
    assert ok(*cr, "reel.rate_max_mps=-4.75", "reel.min_length_m=2.5").reel.min_length_m == 2.5
    assert ok(*cr, "reel.rate_max_mps=15", "reel.max_length_m=200").reel.max_length_m == 200.0
    msg = err(*cr, "reel.rate_max_mps=-4.75", "reel.min_length_m=2.6")
    assert "reel.profile: the profile takes the length to [2.5, 50] m, outside the reel bounds [2.6, 200.0]" in msg, msg
    msg = err(*cr, "reel.rate_max_mps=15", "reel.max_length_m=199.9")
    assert "reel.profile: the profile takes the length to [50, 200] m, outside the reel bounds [0.5, 199.9]" in msg, msg
    # only up to the run's end: the same profile in a 5 s run stays at 126.25 m > 2.6... inside 2.6 - 199.9
    assert ok("reel.profile=constant_rate", "reel.end_s=10", "sim.duration_s=5", "reel.rate_max_mps=15",
              "reel.max_length_m=199.9").sim.duration_s == 5.0


@pytest.mark.parametrize("L0, good", [(0.5, True), (200.0, True), (0.4, False), (200.5, False)])
def test_initial_cable_length_inside_the_reel_bounds(L0, good):
    if good:
        assert ok(f"cable.length_m={L0}").cable.length_m == L0
    else:
        assert err(f"cable.length_m={L0}").endswith(f"cable.length_m: outside the reel's [min_length_m, max_length_m] ({L0})")


# --------------------------------------------------------------------------- sim
@pytest.mark.parametrize("dt, rate, good", [(0.01, 100.0, True), (0.002, 100.0, True), (0.001, 1000.0, True),
                                              (0.02, 100.0, False), (0.003, 100.0, False), (0.004, 100.0, False)])
def test_plant_steps_per_control_period_must_be_a_positive_integer(dt, rate, good):
    sets = [f"sim.plant_dt_s={dt}", f"sim.control_rate_hz={rate}"]
    if good:
        assert ok(*sets).sim.plant_dt_s == dt
    else:
        msg = err(*sets)
        assert "sim.control_rate_hz: plant steps per control period must be an integer" in msg, msg
        assert msg.endswith(f"({1.0 / (dt * rate)})"), msg


# --------------------------------------------------------------------------- scenario cross-checks
def test_atmosphere_altitude_is_only_a_cross_check_of_the_tug_altitude():
    assert ok("atmosphere.altitude_m=0.0").atmosphere.altitude_m == 0.0
    assert ok("atmosphere.altitude_m=1500", "tug.initial_altitude_m=1500").air_altitude_m == 1500.0
    msg = err("atmosphere.altitude_m=5")
    assert msg.startswith("--set: atmosphere.altitude_m: the air is the ISA at the tug's altitude tug.initial_altitude_m = 0 m")
    assert msg.endswith("drop the key or make the two equal (5)"), msg


def test_free_flight_needs_one_segment_and_the_free_flight_trim_and_the_reverse():
    assert ok(path=FREE).trim.by == "free_flight"
    assert err("cable.n_segments=2", path=FREE).endswith(
        "cable.n_segments: free flight (cable.attached=false) needs n_segments=1 (2)")
    assert err("trim.by=angles", path=FREE).endswith(
        "trim.by: free flight (cable.attached=false) needs trim.by=free_flight (angles)")
    assert err("trim.by=free_flight").endswith("trim.by: free_flight needs cable.attached=false (free_flight)")


def test_the_unilateral_cable_needs_the_constraint_projection():
    assert ok("cable.tension_model=unilateral").cable.tension_model == "unilateral"
    assert err("cable.tension_model=unilateral", "sim.project_constraints=false").endswith(
        "cable.tension_model: unilateral needs sim.project_constraints=true (a slack segment is snapped taut by the "
        "projection) (unilateral)")
    assert ok("sim.project_constraints=false").sim.project_constraints is False


# --------------------------------------------------------------------------- loader
@pytest.mark.parametrize("overrides, expected", [
    (None, False), ([], False), (["sim.duration_s=5"], True), ([" sim.duration_s =5"], True),
    (["sim={duration_s: 5, plant_dt_s: 0.002}"], True), (["sim.plant_dt_s=0.001"], False),
    (["vehicle.mass_kg=30", "sim.duration_s=2"], True), (["sim.duration_s_x=1"], False),
    (["sim.duration_s=1=2"], True)])                            # the key ends at the first "="
def test_duration_overridden(overrides, expected):
    assert duration_overridden(overrides) is expected


def test_fault_options_are_appended_with_their_origin():
    cfg = ok(faults=["id=b,target=actuators.elevator,kind=bias,value=0.01,start_s=0.5",
                     "id=j,target=reel,kind=jam,start_s=1"])
    assert [(f.id, f.target, f.kind, f.start_s) for f in cfg.faults] == [
        ("b", "actuators.elevator", "bias", 0.5), ("j", "reel", "jam", 1.0)]
    assert cfg.faults[0].value == 0.01
    assert ok(faults=[]).faults == () and ok().faults == ()
    # a file's own faults come first, the --fault entries after them, numbered on
    p = os.path.join(ROOT, "config", "scenarios", "faults_reel_jam.yaml")
    own = ok(path=p).faults
    both = ok(path=p, faults=["id=x,target=actuators.rudder,kind=bias,value=0.01,start_s=1"]).faults
    assert both[:len(own)] == own and len(both) == len(own) + 1 and both[-1].id == "x"
    msg = err(path=p, faults=["id=x,target=actuators.rudder,kind=bias,value=0.01,start_s=1", "id=y,target"])
    assert msg == f"--fault: faults[{len(own) + 1}]: expected key=value, got 'target' (got 'id=y,target')", msg
    msg = err(faults=["id=x,target=actuators.rudder,kind=bias,value=0.01,start_s=200"])
    # checked against the run (10 s), named by its origin --fault
    assert msg == ("--fault: faults[0].start_s: fault 'x': starts at or after the end of the run "
                   "(sim.duration_s = 10.0) (200.0)"), msg


def test_fault_options_need_a_faults_list():
    from tow_runtime.config import load_yaml_tree
    tree = load_yaml_tree(BASE)
    add_fault_options(tree, None)
    add_fault_options(tree, [])
    assert "faults" not in tree.data
    tree.data["faults"] = {"a": 1}
    with pytest.raises(ConfigError) as ei:
        add_fault_options(tree, ["id=x,target=reel,kind=jam,start_s=1"])
    assert str(ei.value) == f"{BASE}: faults: must be a list (got {{'a': 1}})"
    # named by where the faults key came from
    assert err("faults={a: 1}", faults=["id=x,target=reel,kind=jam,start_s=1"]) == \
        "--set: faults: must be a list (got {'a': 1})"
    tree.data["faults"] = None
    add_fault_options(tree, ["id=x,target=reel,kind=jam,start_s=1"])
    assert tree.data["faults"] == [{"id": "x", "target": "reel", "kind": "jam", "start_s": 1.0}]
    assert tree.origin("faults[0]") == "--fault"


def test_owned_sections_are_built_by_their_owners_only_when_present():
    cfg = ok()
    assert cfg.sensors is None and cfg.autopilot is None and cfg.network is None and cfg.expect == ()
    case1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    cfg = ok("sensors.rate_gyro.noise_std_radps=0.002", path=case1)
    assert type(cfg.sensors).__name__ == "SensorsConfig" and cfg.sensors.rate_gyro.noise_std_radps == 0.002
    assert type(cfg.autopilot).__name__ == "AutopilotConfig"
    msg = err("sensors.rate_gyro.noise=0.002", path=case1)
    assert "sensors.rate_gyro.noise" in msg and "unknown key" in msg, msg


def test_a_section_whose_owner_is_missing_from_the_build_is_refused(monkeypatch):
    import tow_sim.core.config as cfgmod
    case1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    monkeypatch.setitem(cfgmod._SECTION_BUILDERS, "sensors", ("tow_sim.core.no_such_module", "SensorsConfig"))
    msg = err(path=case1)
    assert msg == (f"{case1}: sensors: section not supported by this build "
                   "(tow_sim.core.no_such_module.SensorsConfig missing)"), msg
    monkeypatch.setitem(cfgmod._SECTION_BUILDERS, "sensors", ("tow_sim.core.sensors", "NoSuchConfig"))
    assert err(path=case1).endswith("(tow_sim.core.sensors.NoSuchConfig missing)")


def test_criteria_are_built_with_their_keys_named(tmp_path):
    case1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    msg = err("expect=[{id: a, signal: phi_t_deg, max: 1, colour: red}]", path=case1)
    assert ": expect[0].colour: unknown key (allowed: " in msg and msg.endswith("(got 'red')"), msg


def test_a_relative_trim_table_is_relative_to_the_file_that_names_it(tmp_path):
    """config/autopilot_paper.yaml names trim_tables/paper_vehicle_50m.json: config/trim_tables/...;
    a --set value is relative to the working directory; a missing table names the key and the hint."""
    case1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    want = os.path.join(ROOT, "config", "trim_tables", "paper_vehicle_50m.json")
    assert ok(path=case1).autopilot.trim_table == want
    other = os.path.join(ROOT, "config", "trim_tables", "wake_20m.json")
    assert ok(f"autopilot.trim_table={other}", path=case1).autopilot.trim_table == other
    cwd = os.getcwd()
    os.chdir(os.path.join(ROOT, "config"))
    try:
        assert ok("autopilot.trim_table=trim_tables/wake_20m.json", path=case1).autopilot.trim_table == \
            "trim_tables/wake_20m.json"
    finally:
        os.chdir(cwd)
    msg = err("autopilot.trim_table=nothere.json", path=case1)
    assert msg == "--set: autopilot.trim_table: file not found (make it with tow-sil trim-table) (got 'nothere.json')"
    # a scenario copied elsewhere with the include made absolute and its own relative table
    (tmp_path / "t.json").write_text(open(want).read())
    text = open(case1).read().replace("../", os.path.join(ROOT, "config") + "/")
    scen = tmp_path / "s.yaml"
    scen.write_text(text.replace("  roll: {compensator: unity}", "  roll: {compensator: unity}\n  trim_table: t.json"))
    assert load_scenario(str(scen)).autopilot.trim_table == str(tmp_path / "t.json")
    assert ok("autopilot.trim_table=null", path=case1).autopilot.trim_table is None


def test_criteria_windows_beyond_the_file_duration_fail_a_set_duration_skips_them(tmp_path):
    case1 = os.path.join(ROOT, "config", "scenarios", "case1_lateral_maneuver.yaml")
    cfg = ok(path=case1)
    assert [c.id for c in cfg.expect] == ["starts_behind_p", "phi_t_45_by_12s", "phi_t_sensed_45_by_12s",
                                          "on_the_cable_sphere"]
    assert ok("sim.duration_s=10", path=case1).expect == cfg.expect      # shortened with --set: kept, skipped later
    text = open(case1).read().replace("../", os.path.join(ROOT, "config") + "/")
    scen = tmp_path / "s.yaml"
    scen.write_text(text.replace("duration_s: 20.0", "duration_s: 10.0"))
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(scen))
    assert str(ei.value) == f"{scen}: expect[1].from_s: beyond sim.duration_s = 10.0 (12.0)"
    scen.write_text(text.replace("id: phi_t_sensed_45_by_12s", "id: phi_t_45_by_12s"))
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(scen))
    assert "expect[2].id: duplicate id, also expect[1]" in str(ei.value)
