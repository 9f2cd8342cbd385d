"""Shared fixtures for the URDF tests: the shipped robots (session-scoped, one capsule cache)
and a hypothesis strategy of random chains."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import strategies as st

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


@st.composite
def random_chains(draw, max_bodies: int = 9):
    """Hypothesis: a UrdfChain built directly (no file) — a random tree of fixed, revolute
    and prismatic joints (coordinate or random axes, mimic joints with random multiplier
    and offset), random joint origins (also at the root) and capsules on random bodies."""
    from kinematics.robots import Joint
    from kinematics.robots import urdf_chain as uc
    from kinematics.robots.capsule_fit import Capsule

    nb = draw(st.integers(1, max_bodies))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    parent = np.full(nb, -1, dtype=np.int64)
    origin = np.zeros((nb, 3, 4))
    jtype = np.zeros(nb, dtype=np.int64)
    axis = np.tile([0.0, 0.0, 1.0], (nb, 1))
    qidx = np.full(nb, -1, dtype=np.int64)
    mult, offset = np.ones(nb), np.zeros(nb)
    joints: list[Joint] = []
    for k in range(nb):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        origin[k, :, :3] = q * np.sign(np.linalg.det(q))
        origin[k, :, 3] = rng.uniform(-0.3, 0.3, 3)
        if k == 0:
            continue
        parent[k] = draw(st.integers(0, k - 1))
        jtype[k] = draw(st.sampled_from([uc.FIXED, uc.REVOLUTE, uc.PRISMATIC]))
        if jtype[k] == uc.FIXED:
            continue
        ax = draw(st.sampled_from(["x", "-x", "y", "-y", "z", "-z", "random"]))
        if ax == "random":
            u = rng.normal(size=3)
            axis[k] = u / np.linalg.norm(u)
        else:
            axis[k] = 0.0
            axis[k, "xyz".index(ax[-1])] = -1.0 if ax[0] == "-" else 1.0
        if joints and draw(st.booleans()):  # a mimic of an earlier column
            qidx[k] = draw(st.integers(0, len(joints) - 1))
            mult[k], offset[k] = rng.uniform(-2, 2), rng.uniform(-0.5, 0.5)
        else:
            qidx[k] = len(joints)
            unit = "rad" if jtype[k] == uc.REVOLUTE else "m"
            lim = (-math.pi, math.pi) if unit == "rad" else (-0.4, 0.4)
            joints.append(Joint(f"j{k}", unit, *lim))
    with_cap = [k for k in range(nb) if draw(st.booleans())] or [nb - 1]
    caps = tuple(
        uc.LinkCapsule(f"b{k}", Capsule(tuple(rng.uniform(-0.2, 0.2, 3)),
                                        tuple(rng.uniform(-0.2, 0.2, 3)), 0.02), "declared",
                       math.nan)
        for k in with_cap
    )  # fmt: skip
    return uc.UrdfChain(
        name="rnd", urdf_path=Path("rnd.urdf"), joints=tuple(joints),
        body_names=tuple(f"b{k}" for k in range(nb)),
        body_joint=(None, *(f"j{k}" for k in range(1, nb))), parent=parent, origin=origin,
        jtype=jtype, axis=axis, qidx=qidx, mult=mult, offset=offset, capsules=caps,
        cap_body=np.array(with_cap, dtype=np.int64),
        cap_ends=np.array([[c.capsule.p0, c.capsule.p1] for c in caps]).reshape(-1, 2, 3),
    )  # fmt: skip
