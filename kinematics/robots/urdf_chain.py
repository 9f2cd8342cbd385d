"""URDF robots: kinematic trees of revolute / continuous / prismatic / fixed joints, batched
forward kinematics (Numba) and one capsule per link.

Loading (:func:`load_urdf_chain`) parses the file with ``yourdfpy``, checks the tree (one
root, every link the child of at most one joint — otherwise a closed loop —, no floating or
planar joints, mimic joints following a non-mimic joint) and takes the joint ranges from the
URDF's ``<limit>`` (continuous joints: [-π, π]), each overridable. ``package://NAME/...``
paths resolve through ``package_dirs`` (NAME -> directory) and the install directory of
``example-robot-data`` (:mod:`kinematics.robots.example_robots`); relative paths through the
URDF's folder. Nothing is downloaded.

Joint vector: the moving, non-mimic joints in depth-first order of the tree (URDF order
among siblings); a mimic joint takes multiplier·q[mimicked] + offset.

Forward kinematics: every URDF link ("body") in depth-first order gets
W_child = W_parent · O_joint · M_joint(q) with O the joint's ``<origin>`` and M the rotation
about (revolute) or translation along (prismatic) the unit ``<axis>``; the root link's frame
is the robot's base frame. The step formulas (:func:`joint_motion`, :func:`compose`,
:func:`apply`) are generic ``@njit`` scalar code: the same source, compiled with
:class:`coverings.interval.Interval` arguments, gives the interval enclosures of
:mod:`coverings.urdf_workspace`.

Capsules per link (in the link's frame), first match wins:

1. declared by the caller (``capsules={link: Capsule}``) — taken as given, gap NaN;
2. a link whose only collision element is a ``<sphere>`` (p0 = p1 = centre) or a
   ``<cylinder>`` (the axis from end to end, radius r; gap = r, the caps) — exact;
3. otherwise the smallest capsule along a principal axis containing every collision
   element (mesh vertices, box corners, a cylinder's circumscribed 32-gon prism, spheres as
   balls) — :func:`kinematics.robots.capsule_fit.fit_capsule` — with its gap
   (:func:`~kinematics.robots.capsule_fit.capsule_gap`). These are cached in
   ``<cache_dir>/<robot>.capsules.json`` under a SHA-256 of everything they depend on (mesh
   bytes, element types, sizes, scales, origins, the algorithm version); a stale entry is
   recomputed and the file rewritten.

Links without collision geometry get no capsule (they are still bodies of the tree).
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import tempfile
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from ..params import ConfigError
from . import Joint, check_joint_batch
from .capsule_fit import Capsule, capsule_gap, fit_capsule

log = logging.getLogger(__name__)

FIXED, REVOLUTE, PRISMATIC = 0, 1, 2
_TYPES = {"fixed": FIXED, "revolute": REVOLUTE, "continuous": REVOLUTE, "prismatic": PRISMATIC}
CACHE_SCHEMA = 2  # 2: entries carry entry_sha256
#: Version of the capsule fit and gap algorithms; part of every cache entry's hash.
CAPSULE_ALGORITHM = "pca3x2-minvol-v1;gap-spacing-1mm"
GAP_SPACING = 1e-3  # [m] sampling of the capsule surface for the gap bound
_CYL_SIDES = 32  # circumscribed polygon of a cylinder's rims in fitted unions


# ----------------------------------------------------------------------------------------
# generic step formulas (float64 or Interval)


@njit(cache=True, error_model="numpy", inline="always")
def joint_motion(jtype, value, ax, ay, az):
    """Motion of a joint as a 12-tuple (R row-major (9), t (3)): :func:`motion` of the
    joint's (cos, sin, displacement) — revolute (cos value, sin value, 0), prismatic
    (1, 0, value), fixed (1, 0, 0). u = (ax, ay, az) unit."""
    zero = value * 0.0
    if jtype == REVOLUTE:
        c = math.cos(value)
        s = math.sin(value)
        d = zero
    elif jtype == PRISMATIC:
        c = zero + 1.0
        s = zero
        d = value
    else:
        c = zero + 1.0
        s = zero
        d = zero
    return motion(c, s, d, ax, ay, az)


@njit(cache=True, error_model="numpy", inline="always")
def motion(c, s, d, ax, ay, az):
    """Rotation by the angle of cosine c, sine s about the unit u = (ax, ay, az), then the
    translation d·u, as a 12-tuple: R = c·I + s·[u]x + (1 - c)·u uᵀ, written with each of c
    and s once per entry (tight for intervals). The fused cell kernel
    (:mod:`kinematics.cell_kernel`) calls it with a vectorised sin/cos."""
    return (
        ax * ax + c * (1.0 - ax * ax), ax * ay - c * (ax * ay) - s * az,
        ax * az - c * (ax * az) + s * ay,
        ay * ax - c * (ay * ax) + s * az, ay * ay + c * (1.0 - ay * ay),
        ay * az - c * (ay * az) - s * ax,
        az * ax - c * (az * ax) - s * ay, az * ay - c * (az * ay) + s * ax,
        az * az + c * (1.0 - az * az),
        d * ax, d * ay, d * az,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def compose(a, b):
    """Rigid transforms as 12-tuples (R row-major, t): a · b."""
    return (
        a[0] * b[0] + a[1] * b[3] + a[2] * b[6],
        a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
        a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
        a[3] * b[0] + a[4] * b[3] + a[5] * b[6],
        a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
        a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
        a[6] * b[0] + a[7] * b[3] + a[8] * b[6],
        a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
        a[6] * b[2] + a[7] * b[5] + a[8] * b[8],
        a[0] * b[9] + a[1] * b[10] + a[2] * b[11] + a[9],
        a[3] * b[9] + a[4] * b[10] + a[5] * b[11] + a[10],
        a[6] * b[9] + a[7] * b[10] + a[8] * b[11] + a[11],
    )


@njit(cache=True, error_model="numpy", inline="always")
def apply(a, x, y, z):
    """Transform a (12-tuple) applied to the point (x, y, z)."""
    return (
        a[0] * x + a[1] * y + a[2] * z + a[9],
        a[3] * x + a[4] * y + a[5] * z + a[10],
        a[6] * x + a[7] * y + a[8] * z + a[11],
    )


@njit(cache=True, error_model="numpy", inline="always")
def turn_z(a, c, s):
    """a · Rz for the rotation about z of cosine c, sine s (a 12-tuple): only the first
    two columns of a's rotation change (the joints of :meth:`UrdfChain.reduced_tables`)."""
    return (
        a[0] * c + a[1] * s, a[1] * c - a[0] * s, a[2],
        a[3] * c + a[4] * s, a[4] * c - a[3] * s, a[5],
        a[6] * c + a[7] * s, a[7] * c - a[6] * s, a[8],
        a[9], a[10], a[11],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def slide_z(a, d):
    """a · (translation d along z) (a 12-tuple): d times a's third column added to its t."""
    return (
        a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8],
        a[9] + d * a[2], a[10] + d * a[5], a[11] + d * a[8],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def origin_tuple(origin, k):
    """Row k of an (n, 3, 4) array of transforms as a 12-tuple."""
    o = origin[k]
    return (
        o[0, 0], o[0, 1], o[0, 2], o[1, 0], o[1, 1], o[1, 2], o[2, 0], o[2, 1], o[2, 2],
        o[0, 3], o[1, 3], o[2, 3],
    )  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath=False)
def _frames_kernel(q, parent, origin, jtype, axis, qidx, mult, offset, out):
    """Body frames out (N, n_bodies, 3, 4) for joint vectors q (N, dof)."""
    for n in range(q.shape[0]):
        for k in range(parent.shape[0]):
            i = qidx[k]
            value = 0.0 if i < 0 else mult[k] * q[n, i] + offset[k]
            m = joint_motion(jtype[k], value, axis[k, 0], axis[k, 1], axis[k, 2])
            w = compose(origin_tuple(origin, k), m)
            p = parent[k]
            if p >= 0:
                w = compose(origin_tuple(out[n], p), w)
            f = out[n, k]
            f[0, 0], f[0, 1], f[0, 2], f[0, 3] = w[0], w[1], w[2], w[9]
            f[1, 0], f[1, 1], f[1, 2], f[1, 3] = w[3], w[4], w[5], w[10]
            f[2, 0], f[2, 1], f[2, 2], f[2, 3] = w[6], w[7], w[8], w[11]


@njit(cache=True, error_model="numpy", fastmath=False)
def _segments_kernel(frames, cap_body, cap_ends, out):
    """Capsule axis ends out (N, n_links, 2, 3) from body frames (N, n_bodies, 3, 4)."""
    for n in range(frames.shape[0]):
        for c in range(cap_body.shape[0]):
            w = origin_tuple(frames[n], cap_body[c])
            for e in range(2):
                p = apply(w, cap_ends[c, e, 0], cap_ends[c, e, 1], cap_ends[c, e, 2])
                out[n, c, e, 0] = p[0]
                out[n, c, e, 1] = p[1]
                out[n, c, e, 2] = p[2]


# ----------------------------------------------------------------------------------------
# the model


@dataclass(frozen=True)
class LinkCapsule:
    """A link's capsule (link frame) with where it came from and its gap [m] (NaN: unknown)."""

    link: str
    capsule: Capsule
    source: str  # "declared" | "sphere" | "cylinder" | "fitted"
    gap: float


@dataclass(frozen=True)
class ReducedChain:
    """The body table of :meth:`UrdfChain.reduced_tables`: moving joints only, each about
    (revolute) or along (prismatic) z of its joint frame. Per reduced body k, depth-first
    (parent < k): W_k = W_parent · origin · Rz(v) or · Tz(v), v = mult · q[qidx] + offset;
    W_-1 is the base frame. A FIXED body (parent -1, origin the identity) carries the
    capsules fixed to the base."""

    parent: np.ndarray  # (NR,) int64 reduced parent, -1: the base frame
    origin: np.ndarray  # (NR, 3, 4) joint frame in the parent's frame, its z the joint axis
    jtype: np.ndarray  # (NR,) int64 REVOLUTE / PRISMATIC (FIXED: the base body)
    qidx: np.ndarray  # (NR,) int64 column of q (-1: the base body)
    mult: np.ndarray  # (NR,) mimic multiplier
    offset: np.ndarray  # (NR,) mimic offset [rad or m]
    cap_body: np.ndarray  # (n_links,) int64 reduced body of each capsule
    cap_ends: np.ndarray  # (n_links, 2, 3) capsule axis ends in that body's frame [m]


def _z_to(u: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) with A·z = u (u unit): columns (a, u × a, u), a ⊥ u; a signed
    permutation (exact) when u is a coordinate axis."""
    h = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a = h - (h @ u) * u
    a /= np.linalg.norm(a)
    return np.stack([a, np.cross(u, a), u], axis=1)


def _to44(t34: np.ndarray) -> np.ndarray:
    return np.vstack([t34, [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class UrdfChain:
    """A URDF robot (see the module docstring). Arrays are per body in depth-first order.

    Implements :class:`kinematics.robots.RobotKind`.
    """

    name: str
    urdf_path: Path
    joints: tuple[Joint, ...]
    body_names: tuple[str, ...]
    body_joint: tuple[str | None, ...]  # URDF joint whose child is the body (None: root)
    parent: np.ndarray  # (n_bodies,) int64, -1 for the root
    origin: np.ndarray  # (n_bodies, 3, 4) joint origin in the parent body's frame
    jtype: np.ndarray  # (n_bodies,) int64: FIXED / REVOLUTE / PRISMATIC
    axis: np.ndarray  # (n_bodies, 3) unit joint axis in the joint frame
    qidx: np.ndarray  # (n_bodies,) int64 column of q driving the joint, -1 if fixed
    mult: np.ndarray  # (n_bodies,) mimic multiplier (1 otherwise)
    offset: np.ndarray  # (n_bodies,) mimic offset (0 otherwise)
    capsules: tuple[LinkCapsule, ...]
    cap_body: np.ndarray = field(repr=False)  # (n_links,) body index of each capsule
    cap_ends: np.ndarray = field(repr=False)  # (n_links, 2, 3) axis ends in the body frame

    def __post_init__(self) -> None:
        moving = self.jtype != FIXED
        norm = np.linalg.norm(self.axis[moving], axis=1)
        if not (np.abs(norm - 1.0) <= 1e-12).all():  # also NaN
            k = int(np.flatnonzero(moving)[np.argmax(~(np.abs(norm - 1.0) <= 1e-12))])
            raise ConfigError(f"{self.name}: joint {self.body_joint[k]!r} axis "
                              f"{self.axis[k].tolist()} is not a unit vector")  # fmt: skip

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(c.link for c in self.capsules)

    @property
    def radii(self) -> np.ndarray:
        return np.array([c.capsule.radius for c in self.capsules], dtype=np.float64)

    @property
    def gaps(self) -> np.ndarray:
        """Gap of each link's capsule (n_links,) [m] (NaN for declared capsules)."""
        return np.array([c.gap for c in self.capsules], dtype=np.float64)

    @property
    def link_joint_paths(self) -> tuple[tuple[str, ...], ...]:
        return tuple(self.body_joint_path(self.body_names[b]) for b in self.cap_body)

    def body_joint_path(self, body: str) -> tuple[str, ...]:
        """Moving joints (incl. mimic joints) from the root to ``body``, root first."""
        k = self.body_names.index(body)
        path: list[str] = []
        while k >= 0:
            if self.jtype[k] != FIXED:
                path.append(self.body_joint[k])  # type: ignore[arg-type]
            k = int(self.parent[k])
        return tuple(reversed(path))

    def frames(self, q) -> np.ndarray:
        """Frames of every body (N, n_bodies, 3, 4) [m] in the base frame for q (N, dof)."""
        q = check_joint_batch(self, q)
        out = np.empty((q.shape[0], len(self.body_names), 3, 4))
        _frames_kernel(
            q, self.parent, self.origin, self.jtype, self.axis, self.qidx, self.mult,
            self.offset, out,
        )  # fmt: skip
        return out

    def link_segments(self, q) -> np.ndarray:
        """Capsule axis segments (N, n_links, 2, 3) [m] in the base frame for q (N, dof)."""
        f = self.frames(q)
        out = np.empty((f.shape[0], len(self.capsules), 2, 3))
        _segments_kernel(f, self.cap_body, self.cap_ends, out)
        return out

    def reduced_tables(self) -> ReducedChain:
        """The same kinematics with fewer, simpler steps (:class:`ReducedChain`), for the
        fused cell kernel (:mod:`kinematics.cell_kernel`); frames of the kept bodies and
        capsule ends equal :meth:`link_segments`' to rounding.

        A fixed joint merges its body into its parent's reduced body (its origin composes
        into its children's origins and its capsule ends; fixed bodies from the root into
        the base frame). A moving joint's axis u is turned to z: with a rotation A,
        A·z = u, M_u(v) = A·M_z(v)·Aᵀ, so the reduced origin is O·A and Aᵀ composes into
        the children's origins and the capsule ends. Bodies left with neither capsules nor
        kept children are dropped."""
        nb = len(self.parent)
        rep = np.full(nb, -1, dtype=np.int64)  # reduced body carrying each body (-1: base)
        in_rep = np.empty((nb, 4, 4))  # each body's frame in its reduced body's frame
        parent, origin, jtype, qidx, mult, offset = [], [], [], [], [], []
        for b in range(nb):
            p = int(self.parent[b])
            up, t = (-1, np.eye(4)) if p < 0 else (int(rep[p]), in_rep[p])
            o = t @ _to44(self.origin[b])
            if self.jtype[b] == FIXED:
                rep[b], in_rep[b] = up, o
                continue
            a = np.eye(4)
            a[:3, :3] = _z_to(self.axis[b])
            parent.append(up)
            origin.append((o @ a)[:3])
            jtype.append(int(self.jtype[b]))
            qidx.append(int(self.qidx[b]))
            mult.append(float(self.mult[b]))
            offset.append(float(self.offset[b]))
            rep[b], in_rep[b] = len(parent) - 1, a.T
        cap_body = rep[self.cap_body]
        homog = np.concatenate([self.cap_ends, np.ones((*self.cap_ends.shape[:2], 1))], axis=2)
        cap_ends = np.einsum("cij,cej->cei", in_rep[self.cap_body][:, :3], homog)
        if (cap_body < 0).any():  # capsules fixed to the base: a FIXED body at the mount
            parent = [-1] + [k + 1 if k >= 0 else -1 for k in parent]
            origin = [np.eye(4)[:3], *origin]
            jtype, qidx = [FIXED, *jtype], [-1, *qidx]
            mult, offset = [1.0, *mult], [0.0, *offset]
            cap_body = np.where(cap_body < 0, 0, cap_body + 1)
        keep = np.zeros(len(parent), dtype=bool)
        keep[cap_body] = True
        for k in range(len(parent) - 1, -1, -1):
            if keep[k] and parent[k] >= 0:
                keep[parent[k]] = True
        new = np.cumsum(keep) - 1
        idx = np.flatnonzero(keep)
        par = np.array(parent, dtype=np.int64)[idx]
        return ReducedChain(
            parent=np.where(par >= 0, new[np.maximum(par, 0)], -1).astype(np.int64),
            origin=np.ascontiguousarray(np.array(origin).reshape(-1, 3, 4)[idx]),
            jtype=np.array(jtype, dtype=np.int64)[idx],
            qidx=np.array(qidx, dtype=np.int64)[idx],
            mult=np.array(mult, dtype=np.float64)[idx],
            offset=np.array(offset, dtype=np.float64)[idx],
            cap_body=new[cap_body].astype(np.int64),
            cap_ends=np.ascontiguousarray(cap_ends),
        )

    def motion_weights(self, common: Collection[str] = ()) -> np.ndarray:
        """(n_links, dof) [m per rad or m]: bound on how far any point of each link's capsule
        axis moves per unit of each joint column, over the joint ranges.

        Walking from the link's body to the root, ρ bounds the distance of the axis points
        from the current body's frame origin (at the start: the farther axis end). A
        revolute joint turns the points about an axis through that origin: ≤ ρ per rad; a
        prismatic one moves them 1 per m; a mimic joint ×|multiplier|. Then ρ grows by the
        joint origin's offset |t| and, for a prismatic joint, its largest |value| (the
        triangle inequality). Joints in ``common`` (moving both bodies of a pair rigidly
        together) count 0. The mount is fixed: the bound holds in the cell frame too.
        """
        lo, hi = self.limits()
        out = np.zeros((len(self.capsules), len(self.joints)))
        for c, b in enumerate(self.cap_body):
            rho = float(np.linalg.norm(self.cap_ends[c], axis=1).max())
            k = int(b)
            while k >= 0:
                i, m = int(self.qidx[k]), abs(float(self.mult[k]))
                moving = self.jtype[k] != FIXED and i >= 0
                if moving and self.body_joint[k] not in common:
                    out[c, i] += m * (rho if self.jtype[k] == REVOLUTE else 1.0)
                if moving and self.jtype[k] == PRISMATIC:
                    ends = self.mult[k] * np.array([lo[i], hi[i]]) + self.offset[k]
                    rho += float(np.abs(ends).max())
                rho += float(np.linalg.norm(self.origin[k, :, 3]))
                k = int(self.parent[k])
        return out

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint ranges (lower (dof,), upper (dof,)) [SI]."""
        return (
            np.array([j.lower for j in self.joints], dtype=np.float64),
            np.array([j.upper for j in self.joints], dtype=np.float64),
        )


# ----------------------------------------------------------------------------------------
# loading


def _err(path: Path, element: str, reason: str) -> ConfigError:
    return ConfigError(f"URDF {path}: {element}: {reason}")


def _extra_package_dirs() -> dict[str, Path]:
    from .example_robots import package_dirs

    try:
        return package_dirs()
    except ConfigError:
        return {}


def resolve_filename(
    filename: str, urdf_path: Path, package_dirs: Mapping[str, str | Path] | None = None
) -> Path:
    """A URDF file reference -> local path (``package://``, ``file://``, relative, absolute)."""
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://") :].partition("/")
        dirs = {**_extra_package_dirs(), **{k: Path(v) for k, v in (package_dirs or {}).items()}}
        if pkg not in dirs:
            raise _err(
                urdf_path,
                f"mesh {filename!r}",
                f"package {pkg!r} unknown (known: {sorted(dirs)}; pass package_dirs="
                '{name: directory}, or pip install -e ".[robots]" for example-robot-data)',
            )
        return dirs[pkg] / rest
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    p = Path(filename)
    return p if p.is_absolute() else urdf_path.parent / p


def _origin34(m) -> np.ndarray:
    a = np.eye(4) if m is None else np.asarray(m, dtype=np.float64)
    return np.ascontiguousarray(a[:3, :4])


def _parse(path: Path):
    import yourdfpy
    from lxml import etree

    if not path.is_file():
        raise ConfigError(f"URDF {path}: file not found")
    try:  # strict well-formedness first: yourdfpy recovers from broken XML silently
        etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as e:
        raise ConfigError(f"URDF {path}: cannot be parsed: {e}") from e
    try:
        urdf = yourdfpy.URDF.load(
            str(path), build_scene_graph=False, load_meshes=False,
            build_collision_scene_graph=False, load_collision_meshes=False,
        )  # fmt: skip
    except Exception as e:  # lxml / yourdfpy raise many types
        raise ConfigError(f"URDF {path}: cannot be parsed: {type(e).__name__}: {e}") from e
    if urdf.robot is None or not urdf.robot.links:
        raise ConfigError(f"URDF {path}: no <robot> with <link> elements")
    return urdf.robot


def _tree(path: Path, robot):
    """Depth-first body order, parent joint per body; checks types, loops and roots."""
    links = [lk.name for lk in robot.links]
    if len(set(links)) != len(links):
        dup = sorted({n for n in links if links.count(n) > 1})
        raise _err(path, f"link {dup[0]!r}", "defined more than once")
    joint_names = [j.name for j in robot.joints]
    if len(set(joint_names)) != len(joint_names):
        dup = sorted({n for n in joint_names if joint_names.count(n) > 1})
        raise _err(path, f"joint {dup[0]!r}", "defined more than once")
    parent_joint: dict[str, object] = {}
    children: dict[str, list] = {n: [] for n in links}
    for j in robot.joints:
        if j.type not in _TYPES:
            raise _err(
                path, f"joint {j.name!r}",
                f"type {j.type!r} is not supported (supported: {sorted(_TYPES)})",
            )  # fmt: skip
        for role, ln in (("parent", j.parent), ("child", j.child)):
            if ln not in children:
                raise _err(path, f"joint {j.name!r}", f"{role} link {ln!r} is not defined")
        if j.child in parent_joint:
            other = parent_joint[j.child].name  # type: ignore[attr-defined]
            raise _err(
                path, f"joint {j.name!r}",
                f"link {j.child!r} is already the child of joint {other!r}: closed kinematic"
                " loop (only trees are supported)",
            )  # fmt: skip
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [n for n in links if n not in parent_joint]
    if len(roots) != 1:
        why = "closed kinematic loop" if not roots else f"several root links {roots}"
        raise _err(path, "<robot>", f"{why}: expected one tree with one root link")
    order: list[tuple[str, object]] = []
    stack: list[tuple[str, object]] = [(roots[0], None)]
    while stack:
        name, j = stack.pop()
        order.append((name, j))
        stack.extend((c.child, c) for c in reversed(children[name]))
    if len(order) != len(links):  # unreachable links form a cycle among themselves
        seen = {n for n, _ in order}
        lost = [n for n in links if n not in seen]
        raise _err(path, f"link {lost[0]!r}", "closed kinematic loop (not reachable from root)")
    return order


def _limit(path, j, overrides) -> tuple[float, float]:
    if j.name in overrides:
        lo, hi = overrides[j.name]
        return float(lo), float(hi)
    if j.type == "continuous":
        return -math.pi, math.pi
    lim = j.limit
    if lim is None or lim.lower is None or lim.upper is None:
        raise _err(path, f"joint {j.name!r}", "<limit lower upper> missing; pass limits=")
    return float(lim.lower), float(lim.upper)


def load_urdf_chain(
    urdf_path: str | Path,
    *,
    name: str | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    capsules: Mapping[str, Capsule] | None = None,
    cache_dir: str | Path | None = None,
    package_dirs: Mapping[str, str | Path] | None = None,
) -> UrdfChain:
    """Load a URDF robot (see the module docstring).

    Args:
        urdf_path: the .urdf file.
        name: robot name (default: the URDF's ``<robot name>``).
        limits: joint name -> (lower, upper) [rad or m], overriding the URDF's.
        capsules: link name -> :class:`Capsule` in the link frame, instead of its geometry.
        cache_dir: folder of the capsule cache (the scene's folder); None: no cache.
        package_dirs: ROS package name -> directory, for ``package://`` paths.

    Raises:
        ConfigError: naming the file, the element and the reason.
    """
    path = Path(urdf_path)
    robot = _parse(path)
    order = _tree(path, robot)
    limits = dict(limits or {})
    capsules = dict(capsules or {})
    jmap = {j.name: j for j in robot.joints}
    for jn in limits:
        if jn not in jmap or jmap[jn].type == "fixed":
            movable = [j.name for j in robot.joints if j.type != "fixed"]
            raise _err(path, f"limits[{jn!r}]", f"no such moving joint (joints: {movable})")
    body_names = tuple(n for n, _ in order)
    for ln in capsules:
        if ln not in body_names:
            raise _err(path, f"capsules[{ln!r}]", f"no such link (links: {list(body_names)})")

    joints: list[Joint] = []
    col: dict[str, int] = {}
    for _, j in order:
        if j is not None and j.type != "fixed" and j.mimic is None:  # type: ignore[attr-defined]
            lo, hi = _limit(path, j, limits)
            unit = "m" if j.type == "prismatic" else "rad"  # type: ignore[attr-defined]
            try:
                joints.append(Joint(j.name, unit, lo, hi))  # type: ignore[attr-defined]
            except ConfigError as e:
                raise _err(path, f"joint {j.name!r}", str(e)) from e  # type: ignore[attr-defined]
            col[j.name] = len(joints) - 1  # type: ignore[attr-defined]

    nb = len(order)
    index = {n: k for k, n in enumerate(body_names)}
    parent = np.full(nb, -1, dtype=np.int64)
    origin = np.zeros((nb, 3, 4))
    jtype = np.zeros(nb, dtype=np.int64)
    axis = np.zeros((nb, 3))
    qidx = np.full(nb, -1, dtype=np.int64)
    mult = np.ones(nb)
    offset = np.zeros(nb)
    body_joint: list[str | None] = []
    for k, (_, j) in enumerate(order):
        origin[k] = _origin34(None)
        axis[k] = (0.0, 0.0, 1.0)
        body_joint.append(None if j is None else j.name)  # type: ignore[attr-defined]
        if j is None:
            continue
        parent[k] = index[j.parent]  # type: ignore[attr-defined]
        origin[k] = _origin34(j.origin)  # type: ignore[attr-defined]
        jtype[k] = _TYPES[j.type]  # type: ignore[attr-defined]
        if jtype[k] == FIXED:
            continue
        ax = np.asarray(j.axis if j.axis is not None else (1.0, 0.0, 0.0), dtype=np.float64)  # type: ignore[attr-defined]
        norm = float(np.linalg.norm(ax))
        if not (math.isfinite(norm) and norm > 1e-12):
            raise _err(path, f"joint {j.name!r}", f"<axis xyz> {ax.tolist()} is not a direction")  # type: ignore[attr-defined]
        axis[k] = ax / norm
        mim = j.mimic  # type: ignore[attr-defined]
        if mim is None:
            qidx[k] = col[j.name]  # type: ignore[attr-defined]
            continue
        if mim.joint not in col:
            raise _err(
                path, f"joint {j.name!r}",  # type: ignore[attr-defined]
                f"<mimic joint={mim.joint!r}> must name a moving joint that is not itself a mimic",
            )  # fmt: skip
        qidx[k] = col[mim.joint]
        mult[k] = 1.0 if mim.multiplier is None else float(mim.multiplier)
        offset[k] = 0.0 if mim.offset is None else float(mim.offset)

    link_caps = _link_capsules(path, robot, body_names, capsules, cache_dir, package_dirs, name)
    cap_body = np.array([index[c.link] for c in link_caps], dtype=np.int64)
    cap_ends = np.array(
        [[c.capsule.p0, c.capsule.p1] for c in link_caps], dtype=np.float64
    ).reshape(len(link_caps), 2, 3)
    return UrdfChain(
        name=name or robot.name,
        urdf_path=path,
        joints=tuple(joints),
        body_names=body_names,
        body_joint=tuple(body_joint),
        parent=parent,
        origin=np.ascontiguousarray(origin),
        jtype=jtype,
        axis=np.ascontiguousarray(axis),
        qidx=qidx,
        mult=mult,
        offset=offset,
        capsules=tuple(link_caps),
        cap_body=cap_body,
        cap_ends=np.ascontiguousarray(cap_ends),
    )


# ----------------------------------------------------------------------------------------
# capsules


def _box_corners(size) -> np.ndarray:
    h = 0.5 * np.asarray(size, dtype=np.float64)
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h


def _apply34(t: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ t[:3, :3].T + t[:3, 3]


class _Elements:
    """A link's collision elements as balls (for the fit) and triangles (for the gap)."""

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.radii: list[np.ndarray] = []
        self.triangles: list[np.ndarray] = []
        self.hash = hashlib.sha256(CAPSULE_ALGORITHM.encode())

    def add(self, pts, radii, tris, key: bytes) -> None:
        self.points.append(pts)
        self.radii.append(radii)
        self.triangles.append(tris)
        self.hash.update(key)


def _mesh_triangles(path: Path, element: str, file: Path):
    import trimesh

    if not file.is_file():
        raise _err(path, element, f"mesh file {file} not found")
    try:
        data = file.read_bytes()
        mesh: Any = trimesh.load(str(file), force="mesh")
        tris = np.asarray(mesh.triangles, dtype=np.float64)
    except Exception as e:
        raise _err(path, element, f"mesh {file} cannot be read: {type(e).__name__}: {e}") from e
    if tris.size == 0 or not np.isfinite(tris).all():
        raise _err(path, element, f"mesh {file} has no (finite) triangles")
    return data, np.asarray(mesh.vertices, dtype=np.float64), tris


def _elements(path: Path, link, package_dirs) -> _Elements | None:
    """Collision geometry of a link in its frame; None if it has none."""
    import trimesh

    if not link.collisions:
        return None
    el = _Elements()
    for i, c in enumerate(link.collisions):
        t = np.asarray(c.origin if c.origin is not None else np.eye(4), dtype=np.float64)
        g = c.geometry
        what = f"link {link.name!r} <collision> #{i}"
        key = np.round(t, 15).tobytes()
        if g.mesh is not None:
            file = resolve_filename(g.mesh.filename, path, package_dirs)
            data, verts, tris = _mesh_triangles(path, f"{what} <mesh>", file)
            scale = np.ones(3) if g.mesh.scale is None else np.broadcast_to(g.mesh.scale, (3,))
            scale = np.asarray(scale, dtype=np.float64)
            verts = _apply34(t, verts * scale)
            tris = _apply34(t, (tris * scale).reshape(-1, 3)).reshape(-1, 3, 3)
            key += b"mesh" + hashlib.sha256(data).digest() + scale.tobytes()
            el.add(verts, np.zeros(len(verts)), tris, key)
        elif g.box is not None:
            size = np.asarray(g.box.size, dtype=np.float64)
            m = trimesh.creation.box(extents=size)
            el.add(_apply34(t, _box_corners(size)), np.zeros(8),
                   _apply34(t, m.triangles.reshape(-1, 3)).reshape(-1, 3, 3),
                   key + b"box" + size.tobytes())  # fmt: skip
        elif g.cylinder is not None:
            r, h = float(g.cylinder.radius), float(g.cylinder.length)
            ph = 2 * math.pi * np.arange(_CYL_SIDES) / _CYL_SIDES
            rc = r / math.cos(math.pi / _CYL_SIDES)
            ring = np.stack([rc * np.cos(ph), rc * np.sin(ph), np.zeros_like(ph)], axis=1)
            pts = np.concatenate([ring + (0, 0, -h / 2), ring + (0, 0, h / 2)])
            m = trimesh.creation.cylinder(radius=r, height=h, sections=64)
            el.add(_apply34(t, pts), np.zeros(len(pts)),
                   _apply34(t, m.triangles.reshape(-1, 3)).reshape(-1, 3, 3),
                   key + b"cylinder" + np.array([r, h]).tobytes())  # fmt: skip
        elif g.sphere is not None:
            r = float(g.sphere.radius)
            m = trimesh.creation.icosphere(subdivisions=3, radius=r)
            el.add(_apply34(t, np.zeros((1, 3))), np.array([r]),
                   _apply34(t, m.triangles.reshape(-1, 3)).reshape(-1, 3, 3),
                   key + b"sphere" + np.array([r]).tobytes())  # fmt: skip
        else:
            raise _err(path, what, "no <mesh>, <box>, <cylinder> or <sphere> geometry")
    return el


def _primitive_capsule(link) -> LinkCapsule | None:
    """The exact capsule of a link with a single <sphere> or <cylinder>."""
    if len(link.collisions) != 1:
        return None
    c = link.collisions[0]
    t = np.asarray(c.origin if c.origin is not None else np.eye(4), dtype=np.float64)
    g = c.geometry
    if g.sphere is not None:
        r = float(g.sphere.radius)
        return LinkCapsule(
            link.name, Capsule((0, 0, 0), (0, 0, 0), r).transformed(t), "sphere", 0.0
        )
    if g.cylinder is not None:
        r, h = float(g.cylinder.radius), float(g.cylinder.length)
        cap = Capsule((0, 0, -h / 2), (0, 0, h / 2), r).transformed(t)
        return LinkCapsule(link.name, cap, "cylinder", r)
    return None


def _read_cache(file: Path) -> dict:
    try:
        data = json.loads(file.read_text())
        if data.get("schema") == CACHE_SCHEMA and isinstance(data.get("links"), dict):
            return data["links"]
        log.info("capsule cache %s: other schema, recomputing", file)
    except FileNotFoundError:
        pass
    except (OSError, ValueError) as e:
        log.warning("capsule cache %s unreadable (%s), recomputing", file, e)
    return {}


def _write_cache(file: Path, links: dict) -> None:
    file.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"schema": CACHE_SCHEMA, "links": links}, indent=1, sort_keys=True)
    fd, tmp = tempfile.mkstemp(dir=file.parent, prefix=file.name, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write(text + "\n")
    os.replace(tmp, file)


def _entry_sha256(digest: str, p0, p1, radius: float, gap: float) -> str:
    """Hash of one cache entry's content: an edited capsule or gap is not trusted."""
    text = json.dumps([digest, [float(v) for v in p0], [float(v) for v in p1], radius, gap])
    return hashlib.sha256(text.encode()).hexdigest()


def _cache_entry(digest: str, cap: Capsule, gap: float) -> dict:
    return {
        "hash": digest, "p0": list(cap.p0), "p1": list(cap.p1), "radius": cap.radius,
        "gap_m": gap, "entry_sha256": _entry_sha256(digest, cap.p0, cap.p1, cap.radius, gap),
    }  # fmt: skip


def _cached_capsule(entry, digest: str, file, link: str) -> tuple[Capsule, float] | None:
    """(capsule, gap) of a cache entry for geometry ``digest``, or None (recompute) when it
    is absent, for other geometry, malformed or edited."""
    if not isinstance(entry, dict) or entry.get("hash") != digest:
        return None
    try:
        a, b = [float(v) for v in entry["p0"]], [float(v) for v in entry["p1"]]
        radius, gap = float(entry["radius"]), float(entry["gap_m"])
        ok = len(a) == 3 and len(b) == 3 and radius > 0 and gap >= 0
        p0, p1 = (a[0], a[1], a[2]), (b[0], b[1], b[2])  # IndexError: caught below
        ok = ok and bool(np.isfinite([*p0, *p1, radius, gap]).all())
        ok = ok and entry.get("entry_sha256") == _entry_sha256(digest, p0, p1, radius, gap)
    except (KeyError, TypeError, ValueError, IndexError):
        ok = False
    if not ok:
        log.warning("capsule cache %s: entry of %s malformed or edited, recomputing", file, link)
        return None
    return Capsule(p0, p1, radius), gap


def cache_file(cache_dir: str | Path, robot_name: str) -> Path:
    """Where the capsules of ``robot_name`` are cached in ``cache_dir``."""
    return Path(cache_dir) / f"{robot_name}.capsules.json"


def _link_capsules(path, robot, body_names, declared, cache_dir, package_dirs, name):
    links = {lk.name: lk for lk in robot.links}
    file = cache_file(cache_dir, name or robot.name) if cache_dir is not None else None
    cached = _read_cache(file) if file is not None else {}
    fresh: dict = {}
    out: list[LinkCapsule] = []
    for ln in body_names:
        link = links[ln]
        if ln in declared:
            cap = declared[ln]
            if not (cap.radius > 0 and np.isfinite([*cap.p0, *cap.p1, cap.radius]).all()):
                raise _err(path, f"capsules[{ln!r}]", f"radius must be > 0 and finite: {cap}")
            out.append(LinkCapsule(ln, cap, "declared", math.nan))
            continue
        prim = _primitive_capsule(link)
        if prim is not None:
            out.append(prim)
            continue
        el = _elements(path, link, package_dirs)
        if el is None:
            continue
        digest = el.hash.hexdigest()
        hit = _cached_capsule(cached.get(ln), digest, file, ln)
        if hit is not None:
            cap, gap = hit
        else:
            pts, rad = np.concatenate(el.points), np.concatenate(el.radii)
            cap = fit_capsule(pts, rad)
            gap = capsule_gap(cap, np.concatenate(el.triangles), GAP_SPACING)
            log.info(
                "capsule of %s/%s fitted: r = %.4f m, gap <= %.4f m", name, ln, cap.radius, gap
            )
        fresh[ln] = _cache_entry(digest, cap, gap)
        out.append(LinkCapsule(ln, cap, "fitted", gap))
    if file is not None and fresh != cached:
        _write_cache(file, fresh)
    return out
