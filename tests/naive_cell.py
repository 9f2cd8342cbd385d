"""Slow, obvious reference of a cell's interference (plain numpy, one pose at a time).

Forward kinematics per robot kind from the naive references — the tripod's
:func:`tests.naive.tripod_frame0` (4×4 matrices of eqs 6, 18), the planar arm's
:func:`tests.naive.serial_frame0`, URDF chains' :func:`tests.naive_urdf.urdf_frames_one`
(4×4 matrices from yourdfpy's parsed joints) — moved by the robot's mount; then every
checked pair by :func:`tests.naive.segment_segment` / :func:`tests.naive.segment_box_pieces`
in the box's frame. No kernel of the package is called.
"""

from __future__ import annotations

import functools

import numpy as np

from tests import naive
from tests.naive_urdf import urdf_frames_one


@functools.lru_cache(maxsize=8)
def _parsed(path: str):
    import yourdfpy

    return yourdfpy.URDF.load(path, build_scene_graph=False, load_meshes=False).robot


def _robot_points(robot, q):
    """(links (n_links, 2, 3), boxes [(pose 4×4, lo, hi)]) of one robot in its base frame."""
    from kinematics.robots.planar_arm import PlanarArmRobot
    from kinematics.robots.tripod import TripodRobot
    from kinematics.robots.urdf_chain import UrdfChain

    if isinstance(robot, TripodRobot):
        p = robot.params
        z, psi, theta, phi = (np.array([v]) for v in q)
        x0, y0 = p.base_offset_x, p.base_offset_y
        pts = naive.tripod_frame0(z, psi, theta, phi, p.platform_radius, p.base_radius,
                                  p.tool_offset, x0, y0, "atan2")[0]  # fmt: skip
        links = np.array([[pts[a], pts[b]] for a, b in naive.LINK_POINTS[:10]])
        ext = robot.box_extents[0]
        return links, [(naive.m_1_0(phi, x0, y0)[0], ext[:3], ext[3:])]
    if isinstance(robot, PlanarArmRobot):
        p = robot.params
        q10 = np.zeros((1, 10))
        q10[0, 4:] = q
        pts = naive.serial_frame0(q10, p.link_lengths, p.base_height, p.plane_offset,
                                  p.lambda_sign)[0]  # fmt: skip
        return np.array([[pts[a - 8], pts[b - 8]] for a, b in naive.LINK_POINTS[10:]]), []
    if isinstance(robot, UrdfChain):
        parsed = _parsed(str(robot.urdf_path))
        values = {j.name: float(v) for j, v in zip(robot.joints, q)}
        for j in parsed.joints:
            if j.mimic is not None:
                mult = 1.0 if j.mimic.multiplier is None else j.mimic.multiplier
                off = 0.0 if j.mimic.offset is None else j.mimic.offset
                values[j.name] = mult * values[j.mimic.joint] + off
        frames = urdf_frames_one(parsed, values)
        links = []
        for c in robot.capsules:
            f = frames[c.link]
            ends = np.array([c.capsule.p0, c.capsule.p1], dtype=float)
            links.append(ends @ f[:3, :3].T + f[:3, 3])
        return np.array(links).reshape(-1, 2, 3), []
    raise TypeError(type(robot).__name__)


def cell_geometry(cell, q):
    """(segments (L, 2, 3), boxes [(pose 4×4, lo, hi)] in Cell.box_extents order), cell frame."""
    segs, boxes, k = [], [], 0
    for r, m in zip(cell.robots, cell.mounts):
        n = len(r.joints)
        links, bx = _robot_points(r, q[k : k + n])
        k += n
        m4 = np.vstack([m, [0, 0, 0, 1]])
        segs.append(links @ m[:, :3].T + m[:, 3])
        boxes += [(m4 @ pose, lo, hi) for pose, lo, hi in bx]
    boxes += [(np.eye(4), np.asarray(b.lo), np.asarray(b.hi)) for b in cell.obstacles]
    return np.concatenate(segs), boxes


def pair_clearances_one(cell, q):
    """Clearance (P,) [m] of every checked pair at joint vector q (dof,), Cell.pair_names order."""
    segs, boxes = cell_geometry(cell, np.asarray(q, dtype=float))
    r = cell.radii
    cap, box = cell._pair_arrays()
    out = []
    for a, b in cap:
        d, _, _ = naive.segment_segment(segs[a, :1], segs[a, 1:], segs[b, :1], segs[b, 1:])
        out.append(d[0] - r[a] - r[b])
    for a, j in box:
        pose, lo, hi = boxes[j]
        local = (segs[a] - pose[:3, 3]) @ pose[:3, :3]  # Rᵀ(p - t)
        d, _ = naive.segment_box_pieces(local[:1], local[1:], lo[None], hi[None])
        out.append(d[0] - r[a])
    return np.array(out)
