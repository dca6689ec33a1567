"""The four packages are ament_python packages that colcon builds (in a temporary folder)."""
import os
import shutil
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKGS = ["tow_msgs_py", "tow_runtime", "tow_autopilot", "tow_sim"]


@pytest.mark.skipif(shutil.which("colcon", path=os.path.dirname(sys.executable)) is None
                    and shutil.which("colcon") is None, reason="colcon not installed")
def test_colcon_build(tmp_path):
    colcon = shutil.which("colcon", path=os.path.dirname(sys.executable)) or shutil.which("colcon")
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    p = subprocess.run([colcon, "--log-base", str(tmp_path / "log"), "build", "--base-paths",
                        os.path.join(ROOT, "src"), "--build-base", str(tmp_path / "build"),
                        "--install-base", str(tmp_path / "install")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stdout[-3000:] + p.stderr[-3000:]
    for pkg in PKGS:
        assert f"Finished <<< {pkg}" in p.stdout, p.stdout[-2000:]
    inst = tmp_path / "install"
    for pkg in PKGS:
        assert (inst / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists()
        assert (inst / pkg / "share" / pkg / "package.xml").exists()
    assert (inst / "tow_sim" / "lib" / "tow_sim" / "tow-sil").exists()
    assert (inst / "tow_autopilot" / "lib" / "tow_autopilot" / "tow_autopilot_node").exists()
    # the installed tow_sim imports from the install space
    site = [str(next((inst / pkg / "lib").glob("python3*/site-packages"))) for pkg in PKGS]
    code = "import tow_sim.core.plant, tow_msgs_py.topics, tow_runtime.node, tow_autopilot, sys; print(tow_sim.__file__)"
    q = subprocess.run([sys.executable, "-c", code], env=dict(env, PYTHONPATH=os.pathsep.join(site)),
                       capture_output=True, text=True, cwd=tmp_path)
    assert q.returncode == 0, q.stderr
