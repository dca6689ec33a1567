"""Mutation testing of the pure cores with mutmut (pinned in requirements-mutation.txt).

    python tools/mutation.py [MODULE ...] [--jobs N] [--keep]
    make mutation [MODULES="tow_autopilot/core/scas.py tow_sim/core/reel.py"] [JOBS=2]

MODULE is a path under src/<package>/ (``tow_autopilot/core/scas.py``) or a glob
(``tow_autopilot/core/*``); the default is every core module of MODULES below.  For each module
a work tree is built under build/mutation/<name>/ (the three packages flattened into src/ so that
mutmut's ``mutants/src`` import path finds them before the editable installs, plus tests/ and
config/), mutmut runs the module's test files (TESTS below; mutmut narrows them further to the
tests that call each mutated function) and the kill rate is printed:

    module                             mutants  killed  survived  timeout  other  kill%   time

Numba kernels: mutmut 3 skips decorated functions, so the work tree's copy of a module has its
``@njit(...)`` lines removed and the run sets NUMBA_DISABLE_JIT=1 (the kernels then run as Python:
slow, which is why dynamics.py's list is the kernel-level test_dynamics_contract.py, no plant
runs).  ``@property`` functions stay unmutated (mutmut cannot trampoline them).  Survivors are listed per module (``mutmut show NAME`` in the
work tree's directory prints a mutant's diff); docs/testing.md records them with their test or the
reason they are equivalent.  Not part of ``make test``.
"""
from __future__ import annotations

import argparse
import fnmatch
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("tow_autopilot", "tow_sim", "tow_msgs_py", "tow_runtime")

# module -> test files that exercise it (fast, pure: no network, no long plant runs)
AUTOPILOT_TESTS = ["test_autopilot_config.py", "test_autopilot_discrete.py", "test_autopilot_margins.py",
                   "test_autopilot_modes.py", "test_autopilot_pitch_fig7.py", "test_autopilot_roll_fig5.py",
                   "test_ska_tension_integral.py", "test_ska_flutter_limits.py", "test_autopilot_core_units.py",
                   "test_trimtable.py", "test_autopilot_config_checks.py", "test_design.py",
                   "test_autopilot_contract.py"]
TESTS = {
    "tow_autopilot/core/*": AUTOPILOT_TESTS,
    "tow_msgs_py/frames.py": ["test_msgs_frames.py", "test_msgs_convert.py", "test_frames_algebra.py"],
    "tow_msgs_py/convert.py": ["test_msgs_convert.py", "test_msgs_frames.py", "test_bad_commands.py",
                               "test_convert_contract.py"],
    "tow_sim/core/atmosphere.py": ["test_core_units.py", "test_plant_components.py"],
    # njit modules run as Python (NUMBA_DISABLE_JIT=1): only tests that do not integrate the plant
    "tow_sim/core/reel.py": ["test_core_units.py"],
    "tow_sim/core/tug.py": ["test_plant_components.py::test_tug_kinematics_analytic_and_consistent",
                            "test_plant_components.py::test_coordinated_turn_and_climb_values", "test_core_units.py",
                            "test_tug.py"],
    "tow_sim/core/linearize.py": ["test_linearize.py", "test_linearize_hand.py", "test_autopilot_margins.py",
                                  "test_cli_success.py::test_linearize_json_matches_eq18a"],
    "tow_sim/core/cableangles.py": ["test_cable_angle_axes.py::test_cable_angles_against_scipy_rotation_for_random_attitudes",
                                    "test_cable_angle_axes.py::test_cable_hanging_straight_down_in_earth_axes_has_phi_t_minus_bank"],
    "tow_sim/core/sensors.py": ["test_sensors.py", "test_sensors_contract.py",
                                "test_core_units.py::test_sensor_dcm_is_the_rotation_of_the_quaternion"],
    "tow_sim/core/types.py": ["test_types_contract.py",
                              "test_plant_components.py::test_plant_outputs_fields_match_the_state_and_the_python_formulas"],
    "tow_sim/core/config.py": ["test_scenario_config_checks.py", "test_config_errors.py",
                               "test_autopilot_config_checks.py"],
    "tow_sim/core/trim.py": ["test_trim_contract.py", "test_trim_errors.py"],
    "tow_sim/core/plant.py": ["test_plant_contract.py", "test_cable_break.py", "test_plant_components.py",
                              "test_plant_events_options.py"],
    "tow_sim/core/dynamics.py": ["test_dynamics_contract.py", "test_wake_biot_savart.py",
                                 "test_plant_components.py::test_cable_coefficients_sec_iv",
                                 "test_plant_components.py::test_actuator_second_order_scale_error_and_limits",
                                 "test_core_units.py"],
}
MODULES = ["tow_autopilot/core/discrete.py", "tow_autopilot/core/scas.py", "tow_autopilot/core/maneuver.py",
           "tow_autopilot/core/stationkeeping.py", "tow_autopilot/core/autopilot.py",
           "tow_autopilot/core/trimtable.py", "tow_autopilot/core/design.py", "tow_autopilot/core/config.py",
           "tow_msgs_py/frames.py", "tow_msgs_py/convert.py",
           "tow_sim/core/atmosphere.py", "tow_sim/core/reel.py", "tow_sim/core/tug.py",
           "tow_sim/core/cableangles.py", "tow_sim/core/sensors.py", "tow_sim/core/dynamics.py", "tow_sim/core/linearize.py",
           "tow_sim/core/types.py", "tow_sim/core/config.py", "tow_sim/core/trim.py",
           "tow_sim/core/plant.py"]
# issue 15, helper M2's modules (own block: linsim must come before the tow_autopilot/core/* glob)
TESTS = {"tow_autopilot/core/linsim.py": ["test_autopilot_pitch_fig7.py", "test_autopilot_roll_fig5.py",
                                          "test_autopilot_discrete.py", "test_linsim.py"],
         **TESTS,
         "tow_sim/core/faults.py": ["test_faults_contract.py", "test_faults_compiled.py",
                                    *(f"test_faults.py::{t}" for t in (
                                        "test_sensor_fault_changes_exactly_its_target", "test_noise_fault_is_seeded",
                                        "test_actuator_fault_changes_exactly_its_surface",
                                        "test_reel_jam_freezes_the_length_then_resumes_shifted",
                                        "test_reel_runaway_pays_out_at_its_rate_to_the_bound",
                                        "test_headless_bag_and_summary_with_faults", "test_bad_fault_specs_name_the_entry",
                                        "test_bad_fault_specs_exit_2_with_one_line", "test_fault_option_syntax_and_schedule_ticks",
                                        "test_no_faults_no_machinery", "test_docs_table_lists_exactly_the_kinds_of_the_schema",
                                        "test_a_copy_of_the_faulted_sensors_does_not_touch_the_original")),
                                    "test_cable_break.py::test_break_schema",
                                    "test_cable_break.py::test_break_during_deployment_keeps_the_cable_it_had"],
         "tow_sim/core/turbulence.py": ["test_turbulence.py", "test_turbulence_contract.py"]}
MODULES += ["tow_sim/core/faults.py", "tow_sim/core/turbulence.py", "tow_autopilot/core/linsim.py"]
# tow_sim/core/reference.py is a test oracle, not a core (docs/testing.md): never mutated
NJIT = re.compile(r"^\s*@njit(\(.*\))?\s*$")


def tests_for(module: str) -> list:
    for pat, tests in TESTS.items():
        if fnmatch.fnmatch(module, pat):
            return [t for t in tests if (REPO / "tests" / t.split("::")[0]).exists()]
    raise SystemExit(f"mutation: no test list for {module} (add it to TESTS in {__file__})")


def expand(args: list) -> list:
    out = []
    for a in args or MODULES:
        every = sorted(f"{pk}/{p.relative_to(REPO / 'src' / pk / pk)}"
                       for pk in PACKAGES for p in (REPO / "src" / pk / pk).rglob("*.py"))
        hits = [m for m in every if fnmatch.fnmatch(m, a)]
        if not hits:
            raise SystemExit(f"mutation: no module matches {a!r}")
        out += [h for h in hits if h not in out]
    return out


def build_tree(module: str, work: Path) -> None:
    if work.exists():
        shutil.rmtree(work)
    (work / "src").mkdir(parents=True)
    for pk in PACKAGES:
        shutil.copytree(REPO / "src" / pk / pk, work / "src" / pk,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    shutil.copytree(REPO / "tests", work / "tests", ignore=shutil.ignore_patterns("__pycache__", ".pytest_cache"))
    shutil.copytree(REPO / "config", work / "config")
    shutil.copytree(REPO / "docs", work / "docs", ignore=shutil.ignore_patterns("img"))
    target = work / "src" / module
    text = target.read_text()
    jit = "@njit" in text
    if jit:
        target.write_text("\n".join("" if NJIT.match(line) else line for line in text.split("\n")))
    tests = "".join(f"\n    tests/{t}" for t in tests_for(module))
    (work / "setup.cfg").write_text(
        "[mutmut]\n"
        "source_paths = src\n"
        f"only_mutate = src/{module}\n"
        "also_copy =\n    config\n    docs\n"
        f"pytest_add_cli_args_test_selection ={tests}\n"
        "pytest_add_cli_args =\n    -p\n    no:cacheprovider\n    -m\n    not network\n"
        "use_git_change_detection = false\n"
        # a mutant that loops forever (trim's _balance with lam = 0.5: endless backtracking) is
        # a timeout after 2 x 5 x (its tests' CPU time + 1 s) of CPU time (mutmut's default 15:
        # one such mutant held a run for 20 min)
        "timeout_multiplier = 5.0\n")
    return jit


def results(work: Path) -> dict:
    r = subprocess.run([sys.executable, "-m", "mutmut", "results", "--all", "true"], cwd=work,
                       capture_output=True, text=True)
    status = {}
    for line in r.stdout.splitlines():
        m = re.match(r"\s*(\S+__mutmut_\d+): (.+)$", line)
        if m:
            status[m.group(1)] = m.group(2).strip()
    return status


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("modules", nargs="*", help="modules under src/<package>/ (globs allowed); default: all core modules")
    ap.add_argument("--jobs", type=int, default=2, help="parallel mutant runs (mutmut --max-children)")
    ap.add_argument("--out", default=str(REPO / "build" / "mutation"), help="work trees and results")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for module in expand(args.modules):
        name = module.replace("/", "_").removesuffix(".py")
        work = out / name
        jit = build_tree(module, work)
        env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1", TOW_SIL_MUTATION="1")   # tests may allow mutmut imports
        if jit:
            env["NUMBA_DISABLE_JIT"] = "1"     # the module's kernels are plain Python: so must their callers be
        t0 = time.monotonic()
        r = subprocess.run([sys.executable, "-m", "mutmut", "run", "--max-children", str(args.jobs)],
                           cwd=work, env=env, capture_output=True, text=True)
        wall = time.monotonic() - t0
        (work / "mutmut_run.log").write_text(r.stdout + r.stderr)
        st = results(work)
        n = len(st)
        count = lambda *keys: sum(1 for v in st.values() if v in keys)
        killed, survived, timeout = count("killed"), count("survived"), count("timeout")
        other = n - killed - survived - timeout
        tested = killed + survived + timeout
        rate = 100.0 * (killed + timeout) / tested if tested else float("nan")
        row = {"module": module, "mutants": n, "killed": killed, "survived": survived, "timeout": timeout,
               "other": other, "kill_pct": rate, "wall_s": wall, "returncode": r.returncode,
               "survivors": sorted(k for k, v in st.items() if v == "survived"),
               "others": {k: v for k, v in st.items() if v not in ("killed", "survived", "timeout")}}
        rows.append(row)
        (work / "result.json").write_text(json.dumps(row, indent=1))
        print(f"{module:36s} {n:5d} {killed:6d} {survived:6d} {timeout:6d} {other:5d} {rate:6.1f}% {wall:7.0f} s",
              flush=True)
        for s_ in row["survivors"]:
            print(f"    survived: {s_}")
        if r.returncode != 0 and not n:
            print(r.stdout[-3000:], r.stderr[-3000:], sep="\n")
    print(f"{'module':36s} {'mut':>5s} {'kill':>6s} {'surv':>6s} {'tout':>6s} {'oth':>5s} {'kill%':>7s} {'time':>9s}")
    for row in rows:
        print(f"{row['module']:36s} {row['mutants']:5d} {row['killed']:6d} {row['survived']:6d} {row['timeout']:6d} "
              f"{row['other']:5d} {row['kill_pct']:6.1f}% {row['wall_s']:7.0f} s")
    (out / "summary.json").write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
