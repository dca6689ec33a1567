"""Static checks of the code base, part of `make test`: ruff (the pinned version, ruff.toml) and the
import layers.

Layers (every import statement of every module counts, also the ones inside functions):
  * cores (tow_sim.core, tow_autopilot.core) and the pure runtime modules (tow_runtime.config,
    .types, .timing, .protocol: the config engine, the data types the cores share, the timing
    rules, the launcher protocol) import no ROS / rclpy / message / bag package; of the contract
    (tow_msgs_py) a core imports only the topic table's names (tow_msgs_py.topics: the fault
    schedule checks a link fault's topic), of tow_runtime only its pure modules;
  * tow_autopilot (all of it) never imports tow_sim;
  * tow_sim.core never imports tow_sim's or tow_autopilot's node, launcher or CLI code (only cores,
    the pure runtime modules and the pure modules of tests/test_core_purity.py);
    tow_autopilot.core never imports tow_autopilot.nodes; nothing in tow_sim imports
    tow_autopilot.nodes (the node runtime is tow_runtime's);
  * tow_msgs_py (the contract) imports neither tow_sim, tow_autopilot nor tow_runtime;
    tow_runtime imports neither tow_sim nor tow_autopilot;
  * no module imports another module's private (``_name``) names.
"""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
RUFF_VERSION = "0.17.5"          # = requirements.txt

ROS = ("rclpy", "rosidl_runtime_py", "rosidl_parser", "rosidl_pycommon", "rmw", "rcl_interfaces",
       "builtin_interfaces", "std_msgs", "geometry_msgs", "sensor_msgs", "nav_msgs",
       "diagnostic_msgs", "visualization_msgs", "rosgraph_msgs", "trajectory_msgs", "mcap",
       "mcap_ros2", "rosbags", "ament_index_python")
PURE_CONTRACT = ("tow_msgs_py.topics",)
PURE_RUNTIME = ("tow_runtime.config", "tow_runtime.types", "tow_runtime.timing",
                "tow_runtime.protocol")


def _pure_modules() -> tuple:
    """tow_sim's pure modules outside the cores (the lists of tests/test_core_purity.py, which
    proves they import no ROS package): cores may import them."""
    sys.path.insert(0, str(ROOT / "tests"))
    import test_core_purity as P
    return tuple(m for m in P.CORE_MODULES + P.OPTIONAL_PURE if m.startswith("tow_"))


PURE_OTHER = _pure_modules()


def module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts[1:]                      # src/<pkg>/<pkg>/... -> <pkg>/...
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(source: str, mod: str, is_pkg: bool) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``source`` (module ``mod``)."""
    out = []
    for n in ast.walk(ast.parse(source)):
        if isinstance(n, ast.Import):
            out += [(n.lineno, a.name) for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = mod.split(".")
                base = base[:len(base) - n.level + (1 if is_pkg else 0)]
                target = ".".join(base + ([n.module] if n.module else []))
            else:
                target = n.module
            # 'from pkg import sub' may import the submodule pkg.sub: count both names
            out.append((n.lineno, target))
            out += [(n.lineno, f"{target}.{a.name}") for a in n.names]
    return out


def _under(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violations(mod: str, imported: list[tuple[int, str]]) -> list[str]:
    core = _under(mod, ("tow_sim.core", "tow_autopilot.core")) or mod in PURE_CONTRACT \
        or mod in PURE_RUNTIME
    out = []
    for line, name in imported:
        why = None
        if core and _under(name, ROS):
            why = "a core imports a ROS / bag package"
        elif core and _under(name, ("tow_msgs_py",)) and name != "tow_msgs_py" \
                and not _under(name, PURE_CONTRACT):
            why = f"a core imports a node-only part of the contract (only {', '.join(PURE_CONTRACT)})"
        elif core and _under(name, ("tow_runtime",)) and name != "tow_runtime" \
                and not _under(name, PURE_RUNTIME):
            why = f"a core imports the node-only runtime (only {', '.join(PURE_RUNTIME)})"
        elif _under(mod, ("tow_sim",)) and _under(name, ("tow_autopilot.nodes",)):
            why = "tow_sim imports tow_autopilot.nodes"
        elif _under(mod, ("tow_runtime",)) and _under(name, ("tow_sim", "tow_autopilot")):
            why = "the runtime (tow_runtime) imports tow_sim / tow_autopilot"
        elif _under(mod, ("tow_autopilot",)) and _under(name, ("tow_sim",)):
            why = "tow_autopilot imports tow_sim"
        elif _under(mod, ("tow_sim.core",)) and _under(name, ("tow_sim", "tow_autopilot")) \
                and not _under(name, ("tow_sim.core", "tow_autopilot.core") + PURE_OTHER + PURE_RUNTIME) \
                and name not in ("tow_sim", "tow_autopilot"):
            why = "tow_sim.core imports non-core code"
        elif _under(mod, ("tow_autopilot.core",)) and _under(name, ("tow_autopilot",)) \
                and not _under(name, ("tow_autopilot.core",)) and name != "tow_autopilot":
            why = "tow_autopilot.core imports non-core code"
        elif _under(mod, ("tow_msgs_py",)) and _under(name, ("tow_sim", "tow_autopilot", "tow_runtime")):
            why = "the contract (tow_msgs_py) imports tow_sim / tow_autopilot / tow_runtime"
        if why:
            out.append(f"{mod}:{line}: imports {name}: {why}")
    return out


def all_violations() -> list[str]:
    out = []
    for p in sorted(SRC.glob("*/*/**/*.py")):
        if "build" in p.parts or ".egg-info" in str(p):
            continue
        mod = module_name(p)
        out += violations(mod, imports_of(p.read_text(), mod, p.name == "__init__.py"))
    return out


#: private names imported across modules that predate the check (to be made public by their owners)
PRIVATE_IMPORT_DEBT: set = set()     # none left


def private_imports(source: str, mod: str, is_pkg: bool) -> list[tuple[int, str]]:
    """(line, module.name) of every ``from X import _name`` (a private name of another module;
    ``import x as _x`` aliases and dunders are fine)."""
    out = []
    for n in ast.walk(ast.parse(source)):
        if isinstance(n, ast.ImportFrom):
            for a in n.names:
                if a.name.startswith("_") and not a.name.startswith("__"):
                    base = imports_of(ast.unparse(n), mod, is_pkg)[0][1]
                    out.append((n.lineno, f"{base}.{a.name}"))
    return out


def test_no_private_names_imported_across_modules():
    found = []
    for p in sorted(SRC.glob("*/*/**/*.py")):
        mod = module_name(p)
        for line, name in private_imports(p.read_text(), mod, p.name == "__init__.py"):
            if (mod, name) not in PRIVATE_IMPORT_DEBT:
                found.append(f"{mod}:{line}: imports the private {name}")
    assert not found, "make these names public (or keep them inside their module):\n" + "\n".join(found)
    assert private_imports("from tow_runtime.config import _build\n", "tow_sim.x", False) == \
        [(1, "tow_runtime.config._build")]
    assert private_imports("from .fastcdr import qmul as _qmul\n", "tow_msgs_py.y", False) == []


def test_import_layers():
    found = all_violations()
    assert not found, "import-layer violations:\n" + "\n".join(found)


@pytest.mark.parametrize("mod,src,rule", [
    ("tow_sim.core.plant", "def f():\n    import rclpy\n", "ROS"),
    ("tow_sim.core.plant", "from tow_msgs_py import convert\n", "node-only"),
    ("tow_sim.core.plant", "from tow_msgs_py.bag import BagWriter\n", "node-only"),
    ("tow_autopilot.core.scas", "from tow_sim.core import plant\n", "tow_autopilot imports tow_sim"),
    ("tow_autopilot.nodes.x", "import tow_sim.launch\n", "tow_autopilot imports tow_sim"),
    ("tow_sim.core.sensors", "from tow_autopilot.nodes import autopilot_node\n", "tow_autopilot.nodes"),
    ("tow_sim.core.sensors", "from ..nodes import common\n", "non-core"),
    ("tow_autopilot.core.scas", "from ..nodes.autopilot_node import x\n", "non-core"),
    ("tow_msgs_py.topics", "import std_msgs.msg\n", "ROS"),
    ("tow_msgs_py.fastcdr", "from tow_sim import wire\n", "contract"),
    ("tow_msgs_py.fastcdr", "from tow_runtime import node\n", "contract"),
    ("tow_sim.core.plant", "from tow_msgs_py import frames\n", "node-only"),
    ("tow_sim.core.plant", "from tow_runtime.node import Runtime\n", "node-only runtime"),
    ("tow_autopilot.core.scas", "from tow_runtime import process\n", "node-only runtime"),
    ("tow_runtime.config", "import rclpy\n", "ROS"),
    ("tow_runtime.types", "from tow_msgs_py import convert\n", "node-only"),
    ("tow_runtime.node", "from tow_sim.core import plant\n", "runtime"),
    ("tow_sim.nodes.common", "from tow_autopilot.nodes.autopilot_node import Runtime\n",
     "tow_autopilot.nodes"),
    ("tow_sim.launch", "import tow_autopilot.nodes.autopilot_node\n", "tow_autopilot.nodes"),
])
def test_the_layer_check_catches(mod, src, rule):
    found = violations(mod, imports_of(src, mod, False))
    assert found and all(rule.lower() in f.lower() for f in found), found


def test_the_layer_check_allows_what_the_layers_allow():
    for mod, src in [("tow_sim.core.faults", "from tow_runtime.config import spec\n"),
                     ("tow_sim.core.plant", "from . import dynamics\nfrom .types import TugState\n"),
                     ("tow_sim.core.sensors", "from tow_runtime.types import Measurements\n"),
                     ("tow_autopilot.core.autopilot", "from tow_runtime.config import spec\n"),
                     ("tow_runtime.node", "import rclpy\nfrom tow_msgs_py import qos\n"),
                     ("tow_sim.nodes.plant_node", "from tow_runtime.node import Runtime\n"),
                     ("tow_sim.nodes.plant_node", "import rclpy\nfrom tow_msgs_py import convert\n"),
                     ("tow_msgs_py.fastcdr", "from . import frames\nfrom .topics import MAP\n")]:
        assert violations(mod, imports_of(src, mod, False)) == [], (mod, src)


def test_ruff_is_the_pinned_version_and_passes():
    r = subprocess.run([sys.executable, "-m", "ruff", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split() == ["ruff", RUFF_VERSION], r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format",
                        "concise", "."], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
