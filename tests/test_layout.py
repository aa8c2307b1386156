"""Every package is laid out the way a colcon workspace (Jazzy) expects: ament_python packages, and
chaski_msgs_py as an ament_cmake rosidl interface package; an installed chaski_ros resolves through
ament_index_python the way ``ros2 run chaski_ros agent`` finds it."""

from __future__ import annotations

import configparser
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["chaski_core", "chaski_ros", "chaski_sim"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_ament_python_layout(pkg: str) -> None:
    base = ROOT / pkg
    root = ET.parse(base / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.findtext("export/build_type") == "ament_python"
    assert (base / "resource" / pkg).is_file()
    assert (base / pkg / "__init__.py").is_file()
    cfg = configparser.ConfigParser(interpolation=None)
    cfg.read(base / "setup.cfg")
    assert cfg["develop"]["script_dir"] == f"$base/lib/{pkg}"
    assert cfg["install"]["install_scripts"] == f"$base/lib/{pkg}"
    setup = (base / "setup.py").read_text()
    assert f'package_name = "{pkg}"' in setup and "resource/" in setup


def test_core_never_imports_rclpy() -> None:
    for path in (ROOT / "chaski_core" / "chaski_core").glob("*.py"):
        text = path.read_text()
        assert "import rclpy" not in text and "from rclpy" not in text, path


def test_interface_package_layout() -> None:
    base = ROOT / "chaski_msgs_py"
    root = ET.parse(base / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == "chaski_msgs_py"
    assert root.findtext("export/build_type") == "ament_cmake"
    assert root.findtext("member_of_group") == "rosidl_interface_packages"
    assert "rosidl_default_generators" in [e.text for e in root.findall("buildtool_depend")]
    cmake = (base / "CMakeLists.txt").read_text()
    listed = set(re.findall(r'"((?:msg|action)/\w+\.(?:msg|action))"', cmake))
    on_disk = {str(f.relative_to(base)) for f in [*base.glob("msg/*.msg"), *base.glob("action/*.action")]}
    assert listed == on_disk and "rosidl_generate_interfaces" in cmake
    expected = {"Claim", "Execution", "Ready", "Heartbeat", "LossClaim", "AgentStatus", "FinishWindow"}
    assert {Path(f).stem for f in on_disk if f.startswith("msg/")} == expected
    for name in expected - {"FinishWindow"}:
        fields = (base / "msg" / f"{name}.msg").read_text()
        for field in ("uint16 protocol_version", "string plan_hash", "string sender"):
            assert field in fields, (name, field)


def test_ros2_run_layout(tmp_path: Path) -> None:
    """Installed as colcon installs an ament_python package, chaski_ros and its executables resolve."""
    pytest.importorskip("ament_index_python")
    src = tmp_path / "src"
    shutil.copytree(ROOT / "chaski_ros", src, ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    prefix = tmp_path / "install"
    subprocess.run(
        [sys.executable, "setup.py", "-q", "install", "--prefix", str(prefix), "--single-version-externally-managed",
         "--record", str(tmp_path / "record.txt")],
        cwd=src, check=True, capture_output=True, timeout=120,
    )  # fmt: skip
    code = (
        "import ament_index_python.packages as p, os; "
        "print(p.get_package_prefix('chaski_ros')); print(p.get_package_share_directory('chaski_ros'))"
    )
    env = {**os.environ, "AMENT_PREFIX_PATH": str(prefix)}
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True, text=True, timeout=60)
    got_prefix, share = out.stdout.split()
    assert Path(got_prefix) == prefix and (Path(share) / "package.xml").is_file()
    for exe in ("agent", "robot", "launch", "monitor"):
        path = prefix / "lib" / "chaski_ros" / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
        assert f"'console_scripts', '{exe}'" in path.read_text(), exe
