"""Every package is laid out the way a colcon workspace (ament_python, Jazzy) expects."""

from __future__ import annotations

import configparser
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ["chaski_core", "chaski_ros", "chaski_sim", "chaski_msgs_py"]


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
