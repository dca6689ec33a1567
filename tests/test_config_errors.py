"""Done-when 9: bad config and --set values give a one-line error naming file, key and value, exit code 2."""
import os
import subprocess
import sys

import pytest

from tow_runtime.config import ConfigError
from tow_sim.core.config import load_scenario

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASE = os.path.join(ROOT, "config", "scenarios", "towed_trim.yaml")
TOW_SIL = [sys.executable, "-m", "tow_sim.cli"]

CASES = [
    # (override, key named in the error, text expected in the message)
    ("vehicle.colour=red", "vehicle.colour", "unknown key"),
    ("vehicle.mass_kg=heavy", "vehicle.mass_kg", "must be a number"),
    ("vehicle.mass_kg=.nan", "vehicle.mass_kg", "finite"),
    ("vehicle.mass_kg=-3", "vehicle.mass_kg", "> 0"),
    ("cable.length_m=0", "cable.length_m", "> 0"),
    ("cable.n_segments=0", "cable.n_segments", ">= 1"),
    ("cable.n_segments=2.5", "cable.n_segments", "integer"),
    ("sim.integrator=leapfrog", "sim.integrator", "one of"),
    ("vehicle.inertia_kg_m2=[1, 2]", "vehicle.inertia_kg_m2", "3 elements"),
    ("tug.tow_point_body_m=.inf", "tug.tow_point_body_m", "list"),
    ("sim.control_rate_hz=33", "sim.control_rate_hz", "integer"),
    ("reel.profile=ramp", "reel.ramp_s", "ramp needs"),
    # a reel profile leaving the length bounds: 50 m reeled in at 10 m/s for 10 s
    ("reel.profile=constant_rate", None, None),
]


@pytest.mark.parametrize("override,key,text", [c for c in CASES if c[1]])
def test_bad_value_names_file_key_value(override, key, text):
    with pytest.raises(ConfigError) as ei:
        load_scenario(BASE, [override])
    msg = str(ei.value)
    assert "\n" not in msg
    assert key in msg and text in msg, msg
    if key == override.split("=")[0]:
        assert msg.startswith("--set"), msg   # the value came from --set: the error says so


def test_reel_leaving_bounds():
    with pytest.raises(ConfigError) as ei:
        load_scenario(BASE, ["reel.profile=constant_rate", "reel.rate_max_mps=-10", "reel.end_s=10"])
    assert "reel" in str(ei.value) and "bounds" in str(ei.value)


def _copy_scenario(tmp_path, old="", new=""):
    text = open(BASE).read().replace("../", os.path.join(ROOT, "config") + "/")
    scen = tmp_path / "s.yaml"
    scen.write_text(text.replace(old, new) if old else text)
    return scen


def test_error_in_file_names_the_file(tmp_path):
    veh = tmp_path / "veh.yaml"
    src = open(os.path.join(ROOT, "config", "vehicles", "table1.yaml")).read()
    veh.write_text(src.replace("mass_kg: 30.91", "mass_kg: -30.91"))
    scen = _copy_scenario(tmp_path, os.path.join(ROOT, "config", "vehicles", "table1.yaml"), str(veh))
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(scen))
    assert str(veh) in str(ei.value) and "vehicle.mass_kg" in str(ei.value) and "-30.91" in str(ei.value)


def test_missing_required_key(tmp_path):
    scen = _copy_scenario(tmp_path, "sim: {duration_s: 10.0, ", "sim: {")
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(scen))
    assert "sim.duration_s" in str(ei.value) and "required" in str(ei.value)


def test_invalid_yaml(tmp_path):
    scen = tmp_path / "s.yaml"
    scen.write_text("name: [unclosed\n")
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(scen))
    assert str(scen) in str(ei.value) and "YAML" in str(ei.value)


@pytest.mark.parametrize("args", [["trim", BASE, "--set", "vehicle.mass_kg=nan"],
                                  ["run", BASE, "--mode", "headless", "--out", "OUT", "--set", "cable.n_segments=0"],
                                  ["trim", "/nonexistent.yaml"]])
def test_cli_exit_code_2_one_line(args, tmp_path):
    args = [str(tmp_path) if a == "OUT" else a for a in args]
    p = subprocess.run(TOW_SIL + args, capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    lines = [l for l in p.stderr.splitlines() if l.strip()]
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr


def test_set_list_element():
    """--set name[i]=v sets one element of a list (the campaign's dispersions use it)."""
    cfg = load_scenario(BASE, ["vehicle.inertia_kg_m2[1]=2.5", "flow.wind_ned_mps[1]=3"])
    base = load_scenario(BASE)
    assert cfg.vehicle.inertia_kg_m2 == (base.vehicle.inertia_kg_m2[0], 2.5, base.vehicle.inertia_kg_m2[2])
    assert cfg.flow.wind_ned_mps == (0.0, 3.0, 0.0)


@pytest.mark.parametrize("override,text", [
    ("vehicle.inertia_kg_m2[3]=1", "no [3]"),
    ("vehicle.inertia_kg_m2[1]=-1", "> 0"),
    ("vehicle.mass_kg[0]=1", "not a list"),
    ("vehicle.inertia_kg_m2[x]=1", "malformed key"),
])
def test_set_list_element_errors(override, text):
    with pytest.raises(ConfigError) as ei:
        load_scenario(BASE, [override])
    msg = str(ei.value)
    assert msg.startswith("--set: " + override.split("=")[0]) and text in msg, msg


def test_an_error_inside_a_list_given_by_set_names_set_and_one_from_the_file_names_the_file(tmp_path):
    """A --set value replaces the whole subtree: an error in one of its list elements names
    --set, not the scenario file whose list it replaced; an element left as the file has it
    (the file's list, one field changed by --set) still names the file for its other fields."""
    case1 = "config/scenarios/case1_lateral_maneuver.yaml"
    with pytest.raises(ConfigError) as ei:
        load_scenario(case1, ["expect=[{id: a, signal: tension_tug_N, test: max, bound: 1}]"])
    assert str(ei.value).startswith("--set: expect[0].test: unknown key"), str(ei.value)
    # a file whose own list element is wrong: the file is named
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"include: {os.path.abspath(case1)}\nexpect:\n  - {{id: a, signal: tension_tug_N, bogus: 1}}\n")
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(bad), [])
    assert str(ei.value).startswith(f"{bad}: expect[0].bogus: unknown key"), str(ei.value)
    with pytest.raises(ConfigError) as ei:
        load_scenario(str(bad), ["expect[0].id=b"])
    assert str(ei.value).startswith(f"{bad}: expect[0].bogus: unknown key"), str(ei.value)
