"""The workspace is a standard colcon workspace whose products are usable from outside."""

from __future__ import annotations

import re
import subprocess
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "ros2_ws" / "src"
INSTALL = ROOT / "ros2_ws" / "install"
PYTHON_PACKAGES = ["taspl_core", "taspl_sim", "taspl_teleop"]


def _console_scripts(pkg: str) -> list[str]:
    setup_py = (SRC / pkg / "setup.py").read_text()
    block = re.search(r'"console_scripts":\s*\[(.*?)\]', setup_py, re.S).group(1)
    return re.findall(r'"(\w+)\s*=\s*[\w.]+:\w+"', block)


@pytest.mark.parametrize("pkg", [*PYTHON_PACKAGES, "taspl_msgs"])
def test_package_xml_is_format_3(pkg: str) -> None:
    root = ET.parse(SRC / pkg / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == pkg
    build_type = root.find("export/build_type").text
    assert build_type == ("ament_cmake" if pkg == "taspl_msgs" else "ament_python")


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_ament_python_layout(pkg: str) -> None:
    assert (SRC / pkg / "resource" / pkg).is_file()
    cfg = (SRC / pkg / "setup.cfg").read_text()
    assert f"script_dir=$base/lib/{pkg}" in cfg
    assert f"install_scripts=$base/lib/{pkg}" in cfg
    assert (INSTALL / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).exists()


@pytest.mark.parametrize("pkg", PYTHON_PACKAGES)
def test_executables_land_in_lib_pkg(pkg: str) -> None:
    paths = {exe: INSTALL / pkg / "lib" / pkg / exe for exe in _console_scripts(pkg)}
    missing = [f"{exe} at {path}" for exe, path in paths.items() if not path.is_file()]
    assert not missing, f"not installed by {pkg}: {missing}"
    helps = {
        exe: subprocess.Popen(  # all at once: each is mostly its imports
            ["bash", "-c", f"source {ROOT / 'env.sh'} && {path} --help"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for exe, path in paths.items()
    }
    failed = {}
    for exe, help_run in helps.items():  # every run waited for (or killed) before judging
        try:
            _, err = help_run.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            help_run.kill()
            _, err = help_run.communicate()
            err = f"no answer in 120 s\n{err}"
        if help_run.returncode != 0:
            failed[exe] = err
    assert not failed, "--help failed:\n" + "\n".join(f"{e}: {m}" for e, m in failed.items())


OUTSIDE_PROGRAM = textwrap.dedent(
    """
    import sys, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from taspl_msgs.msg import TaskState

    rclpy.init()
    node = rclpy.create_node("outside_program")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    got = []
    node.create_subscription(TaskState, "/taspl_roundtrip/TaskState/echo", got.append, qos)
    pub = node.create_publisher(TaskState, "/taspl_roundtrip/TaskState", qos)
    deadline = time.monotonic() + 30
    while not got and time.monotonic() < deadline:
        pub.publish(TaskState(s=[1.0, 2.0], names=["x", "xdot"], observed=[0]))
        rclpy.spin_once(node, timeout_sec=0.1)
    if not got:
        sys.exit("no echo within 30 s")
    print("echo:", list(got[0].s), list(got[0].names))
    """
)


@pytest.mark.graph
def test_outside_rclpy_program_talks_to_project_processes(graph, tmp_path: Path) -> None:
    echo = graph.spawn(["dds_roundtrip", "echo"])
    echo.wait_for_log("echoing")
    script = tmp_path / "outside.py"
    script.write_text(OUTSIDE_PROGRAM)
    result = subprocess.run(
        ["bash", "-c", f"source {ROOT / 'env.sh'} && cd / && python {script}"],
        env=graph.env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "echo: [1.0, 2.0] ['x', 'xdot']" in result.stdout
