"""Shared fixtures (the shipped robots and scenes, the example-robot-data folder, signal
dispositions), the installed command and the ``browser`` marker."""

import json
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from abc_traj.model.robot import PlanarArm, example_robot_data_dir

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
PLANAR_2R = ROBOTS / "planar_2r.urdf"
HUMAN_ARM = ROBOTS / "planar_3r_human_arm.urdf"
ERD_ROBOTS = example_robot_data_dir() / "example-robot-data" / "robots"
SCENES = sorted((REPO / "scenes").glob("*.toml"))


def abc_traj(*args, cwd=None) -> subprocess.CompletedProcess:
    """The installed ``abc-traj`` console script."""
    return subprocess.run([str(Path(sys.executable).parent / "abc-traj"), *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test that uses the ``browser`` fixture (headless Chromium) is marked ``browser``."""
    for item in items:
        if "browser" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.browser)


# A test run can start with SIGINT ignored (a shell script's background job, nohup from one): the
# tests of Ctrl-C set the dispositions they assume, for themselves and for the commands they start.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@pytest.fixture
def default_signals() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP as in a terminal's foreground (Python's KeyboardInterrupt
    handler and the defaults), whatever the test run started with (nohup ignores SIGHUP); put
    back afterwards."""
    previous = {signum: signal.getsignal(signum) for signum in STOP_SIGNALS}
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    yield
    for signum, handler in previous.items():
        if handler is not None:  # None: set outside Python, cannot be put back
            signal.signal(signum, handler)


def child_signals(*ignored: signal.Signals) -> Callable[[], None]:
    """A ``preexec_fn`` that starts a command with SIGINT, SIGTERM and SIGHUP at their defaults,
    but for ``ignored`` (as a background job or nohup starts it), whatever this test run inherited."""

    def set_dispositions() -> None:
        for signum in STOP_SIGNALS:
            signal.signal(signum, signal.SIG_IGN if signum in ignored else signal.SIG_DFL)

    return set_dispositions


@pytest.fixture(scope="session")
def planned_scene(tmp_path_factory):
    """The result.json document of a shipped scene planned from the command line (each scene is
    planned once per test run)."""
    from abc_traj.cli import main

    documents = {}

    def planned(scene: Path) -> dict:
        if scene not in documents:
            out = tmp_path_factory.mktemp(scene.stem)
            assert main(["--scene", str(scene), "--no-replay", "--quiet", "--out", str(out)]) == 0
            documents[scene] = json.loads((out / "result.json").read_text())
        return documents[scene]

    return planned


@pytest.fixture(scope="session")
def arm2() -> PlanarArm:
    return PlanarArm(PLANAR_2R)


@pytest.fixture(scope="session")
def arm3() -> PlanarArm:
    return PlanarArm(HUMAN_ARM)


def broken_2r(tmp_path: Path, *changes: tuple[str, str | None, str | None], name: str = "broken.urdf") -> Path:
    """The 2R URDF with some values changed. Each change is (path, attribute, value): path as
    ElementTree's findall takes it below <robot> (e.g. "link[@name='link1']/inertial/mass");
    attribute None removes the element; path "*" with attribute None removes every element."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(PLANAR_2R)
    root = tree.getroot()
    parents = {child: parent for parent in root.iter() for child in parent}
    for where, attribute, value in changes:
        found = root.findall(where)
        assert found, f"nothing at {where}"
        for element in found:
            if attribute is None:
                parents[element].remove(element)
            else:
                element.set(attribute, value)
    path = tmp_path / name
    tree.write(path)
    return path
