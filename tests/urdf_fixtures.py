"""Shared fixtures for the URDF tests: the shipped robots (session-scoped, one capsule cache)."""

from __future__ import annotations

import pytest

from kinematics.params import ConfigError
from kinematics.robots import example_robots as er


def have_robots() -> bool:
    try:
        er.share_dir()
    except ConfigError:
        return False
    return True


needs_robots = pytest.mark.skipif(
    not have_robots(), reason='example-robot-data missing: pip install -e ".[robots]"'
)


@pytest.fixture(scope="session")
def robot_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("capsules")


@pytest.fixture(scope="session")
def ur5(robot_cache):
    return er.load_robot("ur5", cache_dir=robot_cache)


@pytest.fixture(scope="session")
def panda(robot_cache):
    return er.load_robot("panda", cache_dir=robot_cache)
