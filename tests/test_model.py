"""Tests of ``kinematics.model``: the link table, the pair list and its exclusions.

The expected exclusions are written out independently from the rules documented in the
module: *adjacent* bodies share a joint (leg i with the platform edges at E_i, the base
edges at D_i and the turntable; consecutive serial links), *rigid* bodies never move
relative to each other (platform edges and the tool; base edges and the turntable).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from kinematics.config import load_scene
from kinematics.model import (
    KIND_CAPSULE,
    KIND_OBSTACLE,
    KIND_TURNTABLE,
    LINK_ENDPOINTS,
    LINK_NAMES,
    POINT_LABELS,
    TURNTABLE,
    CellModel,
)
from kinematics.params import MM, Box, SerialParams, TripodParams

LEGS = ("leg1", "leg2", "leg3")
PLATFORM = ("platform12", "platform23", "platform31")
BASE = ("base12", "base23", "base31")
SERIAL = ("serial1", "serial2", "serial3")
TRIPOD_BODIES = LEGS + PLATFORM + BASE + ("tool", "turntable")


def expected_exclusions() -> dict[frozenset, str]:
    out = {}
    for i, leg in enumerate(LEGS, start=1):
        for edge in PLATFORM + BASE:
            if str(i) in edge[-2:]:
                out[frozenset((leg, edge))] = "adjacent"
        out[frozenset((leg, "turntable"))] = "adjacent"
    out[frozenset(("serial1", "serial2"))] = "adjacent"
    out[frozenset(("serial2", "serial3"))] = "adjacent"
    for group in (PLATFORM + ("tool",), BASE + ("turntable",)):
        for a, b in itertools.combinations(group, 2):
            out[frozenset((a, b))] = "rigid"
    return out


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def test_link_table():
    assert LINK_NAMES == LEGS + PLATFORM + BASE + ("tool",) + SERIAL
    assert TURNTABLE == 13
    labels = [(POINT_LABELS[a], POINT_LABELS[b]) for a, b in LINK_ENDPOINTS]
    assert labels == [
        ("D1", "E1"), ("D2", "E2"), ("D3", "E3"),
        ("E1", "E2"), ("E2", "E3"), ("E3", "E1"),
        ("D1", "D2"), ("D2", "D3"), ("D3", "D1"),
        ("O", "O'"),
        ("A'", "B'"), ("B'", "C'"), ("C'", "G"),
    ]  # fmt: skip


def test_pairs_of_the_paper_scene(scene):
    m = CellModel.from_scene(scene)
    bodies = LINK_NAMES + ("turntable",)
    assert m.body_names == bodies
    excl = expected_exclusions()
    want = {frozenset(p) for p in itertools.combinations(bodies, 2)} - set(excl)
    got = [frozenset((m.body_names[a], m.body_names[b])) for a, b in m.pairs]
    assert len(got) == len(set(got)), "a pair is listed twice"
    assert set(got) == want
    assert m.n_pairs == 91 - 15 - 2 - 12 == 62
    # each exclusion with its documented reason
    listed = {frozenset((a, b)): why for a, b, why in m.excluded_pairs()}
    assert listed == excl
    # well-formed: a < b, a is a link, kinds match the second body
    assert np.all(m.pairs[:, 0] < m.pairs[:, 1])
    assert np.all(m.pairs[:, 0] < len(LINK_NAMES))
    kinds = np.where(m.pairs[:, 1] == TURNTABLE, KIND_TURNTABLE, KIND_CAPSULE)
    assert np.array_equal(m.pair_kind, kinds)
    # legs are checked against each other, the tool and the far edges
    names = set(m.pair_names())
    for p in ("leg1–leg2", "leg1–tool", "leg1–platform23", "leg1–base23", "serial1–serial3",
              "serial1–turntable", "tool–turntable", "platform12–base12"):  # fmt: skip
        assert p in names


def test_radii_and_classes(scene):
    sc = dataclasses.replace(
        scene,
        tripod=dataclasses.replace(scene.tripod, link_diameter=30 * MM),
        serial=dataclasses.replace(scene.serial, link_diameter=50 * MM),
    )
    m = CellModel.from_scene(sc)
    assert np.allclose(m.radii[:10], 15 * MM) and np.allclose(m.radii[10:13], 25 * MM)
    assert m.radii[TURNTABLE] == 0.0
    caps = m.pair_kind == KIND_CAPSULE
    rsum = m.radii[m.pairs[:, 0]] + m.radii[m.pairs[:, 1]]
    assert np.array_equal(m.class_rsum[m.pair_class[caps]], rsum[caps])
    assert sorted(m.class_rsum) == pytest.approx([30 * MM, 40 * MM, 50 * MM])


@pytest.mark.parametrize("k", [1, 3])
def test_obstacles_pair_with_every_link(scene, k):
    obst = tuple(Box(f"b{i}", (i, 0.0, 0.0), (i + 0.1, 0.1, 0.1)) for i in range(k))
    m = CellModel.from_scene(dataclasses.replace(scene, obstacles=obst))
    assert m.n_pairs == 62 + 13 * k
    assert m.body_names[TURNTABLE + 1 :] == tuple(f"obstacle:b{i}" for i in range(k))
    ob = m.pair_kind == KIND_OBSTACLE
    assert ob.sum() == 13 * k
    assert np.all(m.pairs[ob, 1] > TURNTABLE)
    assert {(a, b) for a, b in m.pairs[ob]} == {
        (a, TURNTABLE + 1 + j) for a in range(13) for j in range(k)
    }
    assert m.obstacles.shape == (k, 6)
    assert np.array_equal(m.obstacles[0], [0, 0, 0, 0.1, 0.1, 0.1])
    whys = {(a, b): w for a, b, w in m.excluded_pairs()}
    assert whys[("turntable", "obstacle:b0")] == "not a link"
    if k > 1:
        assert whys[("obstacle:b0", "obstacle:b1")] == "static"


def test_pair_subsets(scene):
    obst = (Box("b", (0.0, 0.0, 0.0), (0.1, 0.1, 0.1)),)
    sc = dataclasses.replace(scene, obstacles=obst)
    m_all = CellModel.from_scene(sc)
    sub = {k: CellModel.from_scene(sc, pairs=k) for k in ("tripod", "serial", "between")}
    names = {k: set(v.pair_names()) for k, v in sub.items()}
    all_names = set(m_all.pair_names())
    for k in sub:
        assert names[k] <= all_names
    assert names["tripod"] == {
        p for p in all_names if all(b in TRIPOD_BODIES for b in p.split("–"))
    }
    assert len(names["tripod"]) == 28
    assert names["serial"] == {"serial1–serial3"}
    assert len(names["between"]) == 33
    for p in names["between"]:  # one serial link and one tripod body
        a, b = p.split("–")
        assert (a in SERIAL and b in TRIPOD_BODIES) or (b in SERIAL and a in TRIPOD_BODIES)
    # the three subsets partition the link pairs; obstacles only in "all"
    assert names["tripod"] | names["serial"] | names["between"] == {
        p for p in all_names if "obstacle:" not in p
    }
    assert sum(len(v) for v in names.values()) == m_all.n_pairs - 13
    with pytest.raises(ValueError, match="pairs"):
        CellModel.from_scene(scene, pairs="everything")


def test_geometry_vector(scene):
    sc = dataclasses.replace(
        scene,
        tripod=TripodParams(base_offset_x=0.05, base_offset_y=-0.02),
        serial=SerialParams(base_height=-0.25, plane_offset=0.1),
    )
    m = CellModel.from_scene(sc)
    g = m.geom
    assert g[0] == sc.tripod.base_radius and g[1] == sc.tripod.platform_radius
    assert g[2] == sc.tripod.tool_offset and g[3] == 0.05 and g[4] == -0.02
    assert tuple(g[5:8]) == sc.serial.link_lengths and g[8] == -0.25 and g[9] == 0.1
    lo, hi = sc.turntable.box_frame1()
    assert tuple(g[10:13]) == lo and tuple(g[13:16]) == hi


def test_constant_link_lengths_match_the_kinematics(scene):
    """The kernel's constant squared lengths (every link but the legs) equal the lengths of
    the links computed from random configurations, and the legs are marked variable."""
    from kinematics.interference import link_segments

    model = CellModel.from_scene(scene)
    rng = np.random.default_rng(5)
    q = rng.uniform(-2.0, 2.0, (2000, 10))  # any finite q: the lengths do not depend on it
    seg = link_segments(model, q)
    length_sq = np.sum((seg[:, :, 1] - seg[:, :, 0]) ** 2, axis=-1)  # (N, 13)
    assert np.isnan(model.link_length_sq[:3]).all()
    np.testing.assert_allclose(
        length_sq[:, 3:], np.broadcast_to(model.link_length_sq[3:], length_sq[:, 3:].shape),
        rtol=1e-12,
    )  # fmt: skip
    assert np.ptp(length_sq[:, :3]) > 0.01  # the legs do change


def test_shared_kinematics_formulas_never_inherit_fastmath():
    """The batched interference kernel is compiled with fastmath={"contract"}; numba would
    compile its (not IR-inlined) callees with the caller's flags and share that version
    with the coverings (results then depend on which kernel was compiled first). Every
    such jitted function of the modules the kernel calls therefore sets fastmath=False."""
    from numba.core.registry import CPUDispatcher

    from kinematics import segments, serial, sincos, tripod

    found = 0
    for mod in (tripod, serial, segments, sincos):
        for name, obj in vars(mod).items():
            if not isinstance(obj, CPUDispatcher) or obj.__module__ != mod.__name__:
                continue
            if obj.targetoptions.get("inline") == "always":
                continue  # inlined into the caller's IR: compiled as part of the caller
            found += 1
            assert obj.targetoptions.get("fastmath") is False, f"{mod.__name__}.{name}"
    assert found >= 29
