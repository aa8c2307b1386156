"""What can be checked of docker/ without a Docker engine: every file the Dockerfile copies exists,
every ``ros2 run PKG EXE`` of the compose file names a console script that PKG's setup.py
installs, and every plan path it passes exists in the checkout."""

from __future__ import annotations

import os
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
DOCKER = ROOT / "docker"
WS_SRC = "/ws/src/chaski/"


def _console_scripts(pkg: str) -> set[str]:
    text = (ROOT / pkg / "setup.py").read_text()
    block = re.search(r'"console_scripts":\s*\[(.*?)\]', text, re.S)
    assert block, f"{pkg}/setup.py has no console_scripts"
    return set(re.findall(r'"(\w+)\s*=', block.group(1)))


def test_the_dockerfile_copies_only_what_exists() -> None:
    text = (DOCKER / "Dockerfile").read_text()
    assert next(line for line in text.splitlines() if line.startswith("FROM")) == "FROM ros:jazzy"
    sources = [line.split()[1] for line in text.splitlines() if line.startswith("COPY")]
    assert sources
    for src in sources:
        assert (ROOT / src).exists(), src
    for pkg in ("chaski_core", "chaski_msgs_py", "chaski_ros", "chaski_sim"):
        assert f"COPY {pkg} {pkg}" in text and pkg in text.split("--packages-select", 1)[1].splitlines()[0]
        assert (ROOT / pkg / "package.xml").is_file()
    assert os.access(DOCKER / "entrypoint.sh", os.X_OK)


def test_the_compose_services_run_installed_executables_on_existing_plans() -> None:
    compose = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    services = compose["services"]
    assert set(services) == {"sim", "left", "right"}
    domains = set()
    for name, svc in services.items():
        cmd = svc["command"]
        assert cmd[:2] == ["ros2", "run"], name
        pkg, exe = cmd[2], cmd[3]
        assert exe in _console_scripts(pkg), (name, pkg, exe)
        for arg in cmd:
            if arg.startswith(WS_SRC):
                assert (ROOT / arg.removeprefix(WS_SRC)).is_file(), arg
        domains.add(svc["environment"]["ROS_DOMAIN_ID"])
        if name in ("left", "right"):
            assert cmd[cmd.index("--name") + 1] == name and "--use-sim-time" in cmd
    assert len(domains) == 1  # one DDS domain for the team
