"""The collision pair table of a cell, derived from its robots' links and its obstacle boxes.

Every body of the cell — each robot link's capsule (named ``robot/link``) and each obstacle
box (named by the obstacle) — is paired with every other one, except (first reason wins):

1. ``rigid`` — two links of one robot with the same moving joints between the base and them
   (the same rigid body, or bodies joined by fixed joints): their distance never changes;
2. ``adjacent`` — two links of one robot joined by exactly one moving joint (one's joint
   path is the other's plus that joint): they touch at the joint by construction;
3. ``fixed`` — two bodies both fixed in the cell (obstacles, links rigid with a robot's
   base): their distance never changes;
4. ``boxes`` — two boxes (a robot's moving box, e.g. the tripod's turntable, and an obstacle):
   the kernel checks links against boxes only;
5. ``allowed`` — pairs the scene allows (``allowed_pairs``, like MoveIt's ACM / the SRDF's
   ``<disable_collisions link1 link2 reason="..."/>``), with the scene's reason.

A robot kind whose links' joint paths do not say which links share a joint (the tripod, a
closed chain) provides ``pair_exclusion(link_a, link_b) -> (reason, detail) | None``, used
instead of rules 1-2 for pairs inside it. Robots may carry moving boxes (``box_names``,
``box_joint_paths``: bodies after all links). Each excluded pair keeps its reason
(:class:`ExcludedPair`), so the table can be printed.
Robot kinds provide the links' joint paths (:attr:`kinematics.robots.RobotKind.link_joint_paths`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .params import Box, ConfigError
from .robots import RobotKind

REASONS = ("rigid", "adjacent", "fixed", "boxes", "allowed")


@dataclass(frozen=True)
class Body:
    """A collision body: a robot link's capsule or an obstacle box.

    ``joint_path``: the moving joints (``robot/joint``) between the cell frame and the body,
    empty if it is fixed in the cell; ``gap`` [m]: how far its capsule stands off the link's
    geometry (NaN: unknown; 0 for boxes and exact capsules).
    """

    name: str
    kind: str  # "capsule" | "box"
    robot: str | None
    joint_path: tuple[str, ...]
    gap: float = 0.0

    @property
    def fixed(self) -> bool:
        return not self.joint_path


@dataclass(frozen=True)
class AllowedPair:
    """A pair the scene allows to touch (names as in :class:`Body`), with the scene's reason."""

    a: str
    b: str
    reason: str = "allowed by the scene"


@dataclass(frozen=True)
class Pair:
    """A checked pair (indices into :attr:`PairTable.bodies`)."""

    a: int
    b: int
    kind: str  # "capsule-capsule" | "capsule-box"


@dataclass(frozen=True)
class ExcludedPair:
    """A pair left out, with its reason (one of :data:`REASONS`) and a detail."""

    a: int
    b: int
    reason: str
    detail: str


@dataclass(frozen=True)
class PairTable:
    """Bodies of the cell, the pairs checked and the pairs excluded (each pair once, a < b)."""

    bodies: tuple[Body, ...]
    checked: tuple[Pair, ...]
    excluded: tuple[ExcludedPair, ...]

    def names(self, pair: Pair | ExcludedPair) -> tuple[str, str]:
        return self.bodies[pair.a].name, self.bodies[pair.b].name

    def largest_gap(self) -> tuple[float, str | None]:
        """The largest capsule gap [m] over the bodies of checked pairs, and its body."""
        used = {i for p in self.checked for i in (p.a, p.b)}
        known = [(self.bodies[i].gap, self.bodies[i].name) for i in sorted(used)]
        known = [g for g in known if not math.isnan(g[0])]
        return max(known) if known else (0.0, None)

    def text(self) -> str:
        """The table as lines of text (checked pairs, then excluded pairs with reasons)."""
        lines = [f"{len(self.checked)} pairs checked:"]
        for p in self.checked:
            a, b = self.names(p)
            lines.append(f"  {a} -- {b} ({p.kind})")
        lines.append(f"{len(self.excluded)} pairs excluded:")
        for e in self.excluded:
            a, b = self.names(e)
            lines.append(f"  {a} -- {b}: {e.reason} ({e.detail})")
        gap, body = self.largest_gap()
        if body is not None:
            lines.append(f"largest capsule gap: {gap * 1e3:.1f} mm ({body})")
        return "\n".join(lines)


def cell_bodies(robots: Sequence[RobotKind], boxes: Sequence[Box] = ()) -> tuple[Body, ...]:
    """The collision bodies of a cell: every robot's links (in order), then the boxes.

    A robot's optional ``gaps`` attribute (n_links,) [m] fills :attr:`Body.gap`.
    """
    out: list[Body] = []
    seen: set[str] = set()
    for r in robots:
        if r.name in seen:
            raise ConfigError(f"robots: the name {r.name!r} is used twice (names must be unique)")
        seen.add(r.name)
        gaps = getattr(r, "gaps", None)
        for k, (link, path) in enumerate(zip(r.link_names, r.link_joint_paths)):
            gap = math.nan if gaps is None else float(gaps[k])
            out.append(Body(f"{r.name}/{link}", "capsule", r.name,
                            tuple(f"{r.name}/{j}" for j in path), gap))  # fmt: skip
    for r in robots:  # moving boxes of robots, after every link
        for box, path in zip(getattr(r, "box_names", ()), getattr(r, "box_joint_paths", ())):
            out.append(Body(f"{r.name}/{box}", "box", r.name, tuple(f"{r.name}/{j}" for j in path)))
    for b in boxes:
        if b.name in seen or any(x.name == b.name for x in out):
            raise ConfigError(f"obstacles: the name {b.name!r} is used twice")
        seen.add(b.name)
        out.append(Body(b.name, "box", None, ()))
    return tuple(out)


def _structural_reason(a: Body, b: Body, robots: dict) -> tuple[str, str] | None:
    own = robots.get(a.robot) if a.robot is not None and a.robot == b.robot else None
    if own is not None and hasattr(own, "pair_exclusion"):
        prefix = len(own.name) + 1
        why = own.pair_exclusion(a.name[prefix:], b.name[prefix:])
        if why is not None:
            return why
    elif a.robot is not None and a.robot == b.robot:
        if a.joint_path == b.joint_path:
            return "rigid", "same rigid body or fixed joints between them"
        short, long_ = sorted((a.joint_path, b.joint_path), key=len)
        if len(long_) == len(short) + 1 and long_[: len(short)] == short:
            return "adjacent", f"joint {long_[-1]}"
    if a.fixed and b.fixed:
        return "fixed", "both fixed in the cell"
    if a.kind == b.kind == "box":
        return "boxes", "two boxes: links are checked against boxes"
    return None


def derive_pairs(
    robots: Sequence[RobotKind],
    boxes: Sequence[Box] = (),
    allowed_pairs: Sequence[AllowedPair] = (),
) -> PairTable:
    """The pair table of a cell (see the module docstring).

    Raises:
        ConfigError: an ``allowed_pairs`` entry names an unknown body or a body twice.
    """
    bodies = cell_bodies(robots, boxes)
    by_name = {r.name: r for r in robots}
    index = {b.name: i for i, b in enumerate(bodies)}
    allowed: dict[tuple[int, int], str] = {}
    for k, ap in enumerate(allowed_pairs):
        for side in (ap.a, ap.b):
            if side not in index:
                raise ConfigError(
                    f"allowed_pairs[{k}] = ({ap.a!r}, {ap.b!r}): unknown link or obstacle"
                    f" {side!r} (known: {', '.join(index)})"
                )
        if ap.a == ap.b:
            raise ConfigError(f"allowed_pairs[{k}]: {ap.a!r} paired with itself")
        i, j = sorted((index[ap.a], index[ap.b]))
        allowed[(i, j)] = ap.reason
    checked: list[Pair] = []
    excluded: list[ExcludedPair] = []
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            a, b = bodies[i], bodies[j]
            why = _structural_reason(a, b, by_name)
            if why is None and (i, j) in allowed:
                why = ("allowed", allowed[(i, j)])
            if why is not None:
                excluded.append(ExcludedPair(i, j, *why))
            elif a.kind == b.kind == "capsule":
                checked.append(Pair(i, j, "capsule-capsule"))
            else:  # two boxes are excluded above
                checked.append(Pair(i, j, "capsule-box"))
    return PairTable(bodies, tuple(checked), tuple(excluded))
