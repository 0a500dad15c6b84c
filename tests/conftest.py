"""Shared fixtures: the shipped robots and the example-robot-data folder."""

from pathlib import Path

import pytest

from abc_traj.robot import PlanarArm, example_robot_data_dir

REPO = Path(__file__).resolve().parents[1]
ROBOTS = REPO / "robots"
PLANAR_2R = ROBOTS / "planar_2r.urdf"
HUMAN_ARM = ROBOTS / "planar_3r_human_arm.urdf"
ERD_ROBOTS = example_robot_data_dir() / "example-robot-data" / "robots"


@pytest.fixture(scope="session")
def arm2() -> PlanarArm:
    return PlanarArm(PLANAR_2R)


@pytest.fixture(scope="session")
def arm3() -> PlanarArm:
    return PlanarArm(HUMAN_ARM)
