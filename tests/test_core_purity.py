"""Pure cores never import rclpy (or any ROS message package): import every core module in a
fresh interpreter in which those imports fail."""
import os
import pkgutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

CORE_PACKAGES = ["tow_sim.core", "tow_autopilot.core"]
CORE_MODULES = ["tow_sim.closedloop", "tow_sim.runstats", "tow_msgs_py.frames", "tow_runtime.config"]
OPTIONAL_PURE = ["tow_sim.stability", "tow_sim.analysis", "tow_sim.peer", "tow_sim.verdict"]

BLOCKER = r'''
import sys, importlib.abc
BLOCKED = ("rclpy", "rosidl", "rmw", "rcl_interfaces", "std_msgs", "geometry_msgs", "sensor_msgs",
           "nav_msgs", "diagnostic_msgs", "visualization_msgs", "rosgraph_msgs", "builtin_interfaces",
           "trajectory_msgs", "mcap_ros2", "rosbags")
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"core purity: {name} must not be imported by a core module")
        return None
sys.meta_path.insert(0, Block())
import importlib
for mod in sys.argv[1:]:
    importlib.import_module(mod)
print("imported", len(sys.argv) - 1, "modules")
'''


def _modules():
    import importlib
    mods = list(CORE_MODULES)
    for pkg in CORE_PACKAGES:
        p = importlib.import_module(pkg)
        mods.append(pkg)
        mods += [f"{pkg}.{m.name}" for m in pkgutil.iter_modules(p.__path__)]
    for opt in OPTIONAL_PURE:
        try:
            p = importlib.util.find_spec(opt)
        except ModuleNotFoundError:
            p = None
        if p is not None:
            mods.append(opt)
            if p.submodule_search_locations:
                mods += [f"{opt}.{m.name}" for m in pkgutil.iter_modules(p.submodule_search_locations)]
    return mods


def test_blocker_really_blocks():
    p = subprocess.run([sys.executable, "-c", BLOCKER, "rclpy"], capture_output=True, text=True)
    assert p.returncode != 0 and "core purity" in p.stderr


def test_core_modules_import_without_rclpy():
    mods = _modules()
    assert "tow_sim.core.dynamics" in mods and "tow_sim.core.plant" in mods
    p = subprocess.run([sys.executable, "-c", BLOCKER, *mods], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
