"""The derived pair table: UR5, Panda, both in one cell, against a graph-walk reference."""

from __future__ import annotations

import itertools

import pytest

from kinematics.pairs import AllowedPair, derive_pairs
from kinematics.params import Box, ConfigError
from tests.urdf_fixtures import needs_robots, panda, robot_cache, ur5  # noqa: F401

TABLE = Box("table", (-1.0, -1.0, -0.05), (1.0, 1.0, 0.0))
WALL = Box("wall", (0.8, -1.0, 0.0), (0.9, 1.0, 1.5))


def _moving_joints_between(chain, a: str, b: str) -> list[str]:
    """Reference: walk the URDF tree (as an undirected graph) from link a to link b and
    list the non-fixed joints on the way."""
    edges = {}
    for k, name in enumerate(chain.body_names):
        p = int(chain.parent[k])
        if p >= 0:
            edges.setdefault(name, []).append((chain.body_names[p], k))
            edges.setdefault(chain.body_names[p], []).append((name, k))
    stack, seen = [(a, [])], {a}
    while stack:
        node, path = stack.pop()
        if node == b:
            return [chain.body_joint[k] for k in path if chain.jtype[k] != 0]
        for nxt, k in edges.get(node, []):
            if nxt not in seen:
                seen.add(nxt)
                stack.append((nxt, [*path, k]))
    raise AssertionError("not connected")


def _reference(chains, boxes, allowed):
    """Expected reason per pair of names (None: checked), written from the definitions."""
    bodies = [(c, f"{c.name}/{ln}", ln) for c in chains for ln in c.link_names]
    bodies += [(None, b.name, None) for b in boxes]
    out = {}
    for (ca, na, la), (cb, nb, lb) in itertools.combinations(bodies, 2):
        fixed_a = ca is None or not _moving_joints_between(ca, ca.body_names[0], la)
        fixed_b = cb is None or not _moving_joints_between(cb, cb.body_names[0], lb)
        reason = None
        if ca is not None and ca is cb:
            n = len(_moving_joints_between(ca, la, lb))
            reason = "rigid" if n == 0 else "adjacent" if n == 1 else None
        if reason is None and fixed_a and fixed_b:
            reason = "fixed"
        if reason is None and ({na, nb} in [{p.a, p.b} for p in allowed]):
            reason = "allowed"
        out[frozenset((na, nb))] = reason
    return out


def _as_reasons(table):
    got = {frozenset(table.names(p)): None for p in table.checked}
    for e in table.excluded:
        key = frozenset(table.names(e))
        assert key not in got, f"pair {key} listed twice"
        got[key] = e.reason
    return got


@needs_robots
def test_ur5_alone(ur5):  # noqa: F811
    allowed = [AllowedPair("ur5/base_link", "ur5/upper_arm_link", "Never")]
    table = derive_pairs([ur5], [TABLE, WALL], allowed)
    n = len(ur5.link_names) + 2
    assert len(table.checked) + len(table.excluded) == n * (n - 1) // 2
    assert _as_reasons(table) == _reference([ur5], [TABLE, WALL], allowed)
    ex = {frozenset(table.names(e)): e for e in table.excluded}
    assert ex[frozenset(("ur5/wrist_3_link", "ur5/ee_link"))].reason == "rigid"
    adj = ex[frozenset(("ur5/upper_arm_link", "ur5/forearm_link"))]
    assert (adj.reason, adj.detail) == ("adjacent", "joint ur5/elbow_joint")
    assert ex[frozenset(("ur5/wrist_2_link", "ur5/ee_link"))].reason == "adjacent"
    assert ex[frozenset(("ur5/base_link", "table"))].reason == "fixed"
    assert ex[frozenset(("table", "wall"))].reason == "fixed"
    al = ex[frozenset(("ur5/base_link", "ur5/upper_arm_link"))]
    assert (al.reason, al.detail) == ("allowed", "Never")
    checked = {frozenset(table.names(p)): p.kind for p in table.checked}
    assert checked[frozenset(("ur5/forearm_link", "table"))] == "capsule-box"
    assert checked[frozenset(("ur5/upper_arm_link", "ur5/wrist_2_link"))] == "capsule-capsule"
    assert "largest capsule gap" in table.text() and "adjacent (joint" in table.text()


@needs_robots
def test_panda_alone(panda):  # noqa: F811
    allowed = [AllowedPair("panda/panda_leftfinger", "panda/panda_rightfinger", "Default")]
    table = derive_pairs([panda], [TABLE], allowed)
    assert _as_reasons(table) == _reference([panda], [TABLE], allowed)
    ex = {frozenset(table.names(e)): e.reason for e in table.excluded}
    assert ex[frozenset(("panda/panda_link7", "panda/panda_hand"))] == "rigid"  # link8 fixed
    assert ex[frozenset(("panda/panda_link6", "panda/panda_hand"))] == "adjacent"
    assert ex[frozenset(("panda/panda_hand", "panda/panda_leftfinger"))] == "adjacent"
    assert ex[frozenset(("panda/panda_link7", "panda/panda_rightfinger"))] == "adjacent"
    assert ex[frozenset(("panda/panda_leftfinger", "panda/panda_rightfinger"))] == "allowed"
    # without the allowance the two fingers (two different prismatic joints) are checked
    plain = derive_pairs([panda], [TABLE])
    assert frozenset(("panda/panda_leftfinger", "panda/panda_rightfinger")) in {
        frozenset(plain.names(p)) for p in plain.checked
    }


@needs_robots
def test_two_robots(ur5, panda):  # noqa: F811
    table = derive_pairs([ur5, panda], [TABLE])
    assert _as_reasons(table) == _reference([ur5, panda], [TABLE], [])
    ex = {frozenset(table.names(e)): e.reason for e in table.excluded}
    assert ex[frozenset(("ur5/base_link", "panda/panda_link0"))] == "fixed"
    checked = {frozenset(table.names(p)) for p in table.checked}
    assert frozenset(("ur5/shoulder_link", "panda/panda_link0")) in checked
    gap, body = table.largest_gap()
    assert body is not None and gap == max(ur5.gaps.max(), panda.gaps.max())


@needs_robots
def test_bad_allowed_pairs_and_names(ur5):  # noqa: F811
    with pytest.raises(ConfigError, match=r"allowed_pairs\[1\].*unknown link or obstacle"
                       r" 'ur5/elbow_link'"):  # fmt: skip
        derive_pairs([ur5], [TABLE], [AllowedPair("ur5/base_link", "table"),
                                      AllowedPair("ur5/elbow_link", "table")])  # fmt: skip
    with pytest.raises(ConfigError, match="paired with itself"):
        derive_pairs([ur5], [TABLE], [AllowedPair("table", "table")])
    with pytest.raises(ConfigError, match="used twice"):
        derive_pairs([ur5, ur5], [])
    with pytest.raises(ConfigError, match="used twice"):
        derive_pairs([ur5], [TABLE, TABLE])
