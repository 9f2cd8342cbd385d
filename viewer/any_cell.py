"""The viewer for any cell (scene schema 2: tripods, planar arms, URDF robots at mounts):
every robot drawn from its capsules, obstacle boxes, the interference of
:meth:`kinematics.cell.Cell.check` after every update (colliding links red, the pair list,
the clearance line between the closest pair), and for URDF robots optionally their visual
meshes (viser's URDF support) with the capsules as an overlay.

The paper's cell keeps its own viewer (:class:`viewer.cell_view.CellView`); this one knows
no robot kind: joints, links and pairs come from the :class:`~kinematics.cell.Cell`. Scene
graph::

    /floor                       ground grid
    /obstacles/<name>            obstacle boxes (cell frame)
    /links/<robot>/<link>        capsules, posed every update from Cell.link_segments
    /urdf/<robot>                a URDF robot's mount frame; its visual meshes below
    /clearance/{line,a,b,label}  the least-clearance pair's closest points
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser

from kinematics.params import DEG, MM
from kinematics.scene_file import CellFile, load_cell

from . import meshes, palette
from .poses import IDENTITY_WXYZ, send_pose, wxyz_from_matrix, wxyz_z_to

log = logging.getLogger(__name__)

#: a capsule is re-built when its axis length changes by more than this [m] (tripod legs)
RELENGTH_TOL = 1e-4
ROBOT_COLORS = (palette.SERIAL, palette.LEG_OUTER, (190, 140, 40), (120, 130, 150))


@dataclass(frozen=True)
class CellSummary:
    """What one update of :class:`AnyCellView` found (SI inside; :meth:`text` in mm / deg)."""

    q: np.ndarray  # (dof,) joint vector [SI]
    colliding: tuple[str, ...]  # names of the colliding pairs (Cell.pair_names)
    colliding_clearance: tuple[float, ...]  # their clearances [m] (≤ 0)
    min_clearance: float  # [m]
    min_pair: str
    closest: np.ndarray  # (2, 3) closest points of min_pair, cell frame [m]
    red: tuple[str, ...]  # links and obstacles drawn red ("robot/link", "obstacle:<n>")
    seconds: float = 0.0

    @property
    def collides(self) -> bool:
        return bool(self.colliding)

    def text(self, cf: CellFile) -> str:
        pose = ", ".join(f"{k}={v:g}" for k, v in cf.to_edge(self.q).items())
        lines = [f"pose: {pose}"]
        if self.colliding:
            lines.append(f"colliding pairs ({len(self.colliding)}): " + ", ".join(self.colliding))
        else:
            lines.append("colliding pairs: none")
        lines.append(f"minimum clearance: {self.min_clearance / MM:.1f} mm ({self.min_pair})")
        return "\n".join(lines)


def joint_label(cf: CellFile, k: int) -> str:
    """'ur5: shoulder_pan_joint [°]' — slider label of joint k."""
    j = cf.cell.joints[k]
    robot, _, name = j.name.partition(".")
    return f"{robot}: {name} [{'°' if j.unit == 'rad' else 'mm'}]"


def edge_factor(cf: CellFile, k: int) -> float:
    """SI per slider unit of joint k (DEG or MM)."""
    return DEG if cf.cell.joints[k].unit == "rad" else MM


class AnyCellView:
    """Any cell in a viser server, driven from Python (``set_q``, ``set_named_pose``) or its
    GUI (:class:`viewer.any_cell_gui.AnyCellGui`).

    Args:
        scene: a :class:`CellFile` or a scene file path.
        host, port: where a new server binds (0 = any free port).
        pose: start at this named pose (None: the scene's [pose]).
        urdf_meshes: load URDF robots' visual meshes (shown by default).
        segments: capsule tessellation.
    """

    def __init__(
        self,
        scene: CellFile | str | Path,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        pose: str | None = None,
        urdf_meshes: bool = True,
        segments: int = meshes.DEFAULT_SEGMENTS,
        range_check: bool = True,
    ) -> None:
        from .any_cell_gui import AnyCellGui

        if not isinstance(scene, CellFile):
            scene = load_cell(scene, range_check=range_check)
        self.cf = scene
        self.cell = cell = self.cf.cell
        self.home = self.cf.pose if pose is None else self.cf.pose_named(pose).q
        self.home = np.array(self.home, dtype=np.float64)
        self.q = self.home.copy()
        cell.check(self.q[None])  # compile before the server starts
        self._lock = threading.RLock()
        self._listeners: list[Callable[[CellSummary], None]] = []
        self._stop: threading.Event | None = None
        self.last: CellSummary | None = None
        self.problems: list[str] = []  # shown in the GUI (e.g. URDF meshes that failed)
        self.server = viser.ViserServer(
            host=host, port=port, label=f"multirobot · {self.cf.name}", verbose=False
        )
        self._segments = segments
        self._build_scene(urdf_meshes)
        self.gui = AnyCellGui(self)
        self.update()

    # ------------------------------------------------------------------ public API
    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    @property
    def link_names(self) -> tuple[str, ...]:
        return tuple(f"{r.name}/{ln}" for r in self.cell.robots for ln in r.link_names)

    def add_update_listener(self, fn: Callable[[CellSummary], None]) -> None:
        self._listeners.append(fn)

    def set_q(self, q) -> CellSummary:
        """Go to joint vector q (dof,) [SI]; sliders follow."""
        q = np.array(q, dtype=np.float64).reshape(-1)
        if q.shape != (self.cell.dof,):
            raise ValueError(f"q: expected ({self.cell.dof},) {self.cell.joint_names}")
        with self._lock, self.server.atomic():
            self.q = q
            self.gui.sync(q)
            return self.update()

    def set_named_pose(self, name: str) -> CellSummary:
        return self.set_q(self.cf.pose_named(name).q)

    def reset(self) -> CellSummary:
        return self.set_q(self.home)

    def follow_sliders(self) -> CellSummary:
        """Read every slider (under the lock) and update."""
        with self._lock:
            self.q = self.gui.slider_q(self.q)
            return self.update()

    def update(self) -> CellSummary:
        """Check the current q, pose the capsules and URDF meshes, colour, mark clearance."""
        with self._lock:
            t0 = time.perf_counter()
            q = self.q
            res = self.cell.check(q[None], threads=1)
            clear = self.cell.pair_clearances(q[None])[0]
            names = self.cell.pair_names
            hit = np.flatnonzero(clear <= 0.0)
            red = self._red(hit)
            k = int(res.min_pair[0])
            closest = self.cell.closest_points(q[None])[0, k] if names else np.zeros((2, 3))
            with self.server.atomic():
                self._pose_links(q)
                self._pose_urdf(q)
                poses = self.cell.box_poses(q[None])[0]
                for h, m in zip(self.boxes.values(), poses):
                    send_pose(h, wxyz_from_matrix(m[:, :3]), m[:, 3])
                self._colour(red)
                self._mark_clearance(closest, float(res.clearance[0]) if names else np.inf)
            s = CellSummary(
                q.copy(),
                tuple(names[i] for i in hit),
                tuple(float(clear[i]) for i in hit),
                float(res.clearance[0]) if names else float("inf"),
                names[k] if names else "(no pairs)",
                closest,
                red,
                time.perf_counter() - t0,
            )
            self.last = s
            for fn in self._listeners:
                fn(s)
            return s

    def serve(self) -> None:
        self._stop = threading.Event()
        try:
            while not self._stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            log.info("interrupted")
        finally:
            self.server.stop()

    def close(self) -> None:
        if self._stop is not None:
            self._stop.set()
        else:
            self.server.stop()

    # ------------------------------------------------------------------ scene
    def _build_scene(self, urdf_meshes: bool) -> None:
        sc = self.server.scene
        cell = self.cell
        segs = cell.link_segments(self.q[None])[0]
        lo = np.min(segs.reshape(-1, 3), axis=0)
        floor = min(0.0, float(lo[2]) - 0.05)
        for b in cell.obstacles:
            floor = min(floor, float(b.lo[2]))
        sc.add_grid("/floor", 4.0, 4.0, cell_size=0.1, section_size=0.5, position=(0, 0, floor))
        self.obstacles: dict[str, viser.MeshHandle] = {}
        for b in cell.obstacles:
            verts, faces = meshes.mesh_arrays(meshes.box(b.lo, b.hi))
            self.obstacles[b.name] = sc.add_mesh_simple(
                f"/obstacles/{b.name}", verts, faces, color=palette.OBSTACLE
            )
        # robots' moving boxes (the tripod's turntable), posed every update
        self.box_names = [f"{r.name}/{b}" for r in cell.robots for b in getattr(r, "box_names", ())]
        self.boxes: dict[str, viser.MeshHandle] = {}
        for name, ext in zip(self.box_names, cell.box_extents):
            verts, faces = meshes.mesh_arrays(meshes.box(ext[:3], ext[3:]))
            self.boxes[name] = sc.add_mesh_simple(f"/boxes/{name}", verts, faces,
                                                  color=palette.TURNTABLE)  # fmt: skip
        self.link_colors: list[tuple[int, int, int]] = []
        for i, r in enumerate(cell.robots):
            self.link_colors += [ROBOT_COLORS[i % len(ROBOT_COLORS)]] * len(r.link_names)
        self.links: list[viser.MeshHandle | None] = [None] * cell.n_links
        self._lengths = np.full(cell.n_links, np.nan)
        self._color_sent: dict[str, tuple[int, int, int]] = {}
        rad = 0.2 * float(np.min(cell.radii)) if cell.n_links else 0.005
        verts, faces = meshes.mesh_arrays(meshes.rod(1.0, rad, segments=12))
        self.clearance_line = sc.add_mesh_simple(
            "/clearance/line", verts, faces, color=palette.CLEARANCE, cast_shadow=False
        )
        self.clearance_ends = [
            sc.add_icosphere(f"/clearance/{k}", radius=2 * rad, color=palette.CLEARANCE)
            for k in "ab"
        ]
        self.clearance_label = sc.add_label("/clearance/label", "", anchor="bottom-left")
        #: robot -> (ViserUrdf, q column of each actuated URDF joint, mount frame)
        self.urdf: dict[str, tuple] = {}
        if urdf_meshes:
            self._add_urdf_meshes()
        centre = 0.5 * (lo + np.max(segs.reshape(-1, 3), axis=0))
        size = float(np.max(np.ptp(segs.reshape(-1, 3), axis=0))) + 0.3
        self.server.initial_camera.position = tuple(centre + size * np.array([-0.6, -0.8, 0.5]))
        self.server.initial_camera.look_at = tuple(centre)

    def _add_urdf_meshes(self) -> None:
        from .urdf_meshes import add_urdf

        sc = self.server.scene
        k0 = 0
        for robot, mount in zip(self.cell.robots, self.cell.mounts):
            cols = list(range(k0, k0 + len(robot.joints)))
            k0 += len(robot.joints)
            path = getattr(robot, "urdf_path", None)
            if path is None:
                continue
            frame = sc.add_frame(f"/urdf/{robot.name}", wxyz=wxyz_from_matrix(mount[:, :3]),
                                 position=mount[:, 3], show_axes=False)  # fmt: skip
            try:
                vu, order = add_urdf(self.server, robot, f"/urdf/{robot.name}")
            except Exception as exc:  # shown in the GUI, the capsules still work
                log.exception("URDF meshes of %s", robot.name)
                self.problems.append(f"{robot.name}: visual meshes not shown ({exc})")
                frame.remove()
                continue
            self.urdf[robot.name] = (vu, [cols[i] for i in order], frame)

    def show_urdf(self, on: bool) -> None:
        """Show / hide the URDF robots' visual meshes."""
        for _, _, frame in self.urdf.values():
            frame.visible = on

    def show_capsules(self, on: bool) -> None:
        for h in self.links:
            if h is not None:
                h.visible = on

    def _pose_links(self, q: np.ndarray) -> None:
        segs = self.cell.link_segments(q[None])[0]
        radii = self.cell.radii
        names = self.link_names
        for i, (p0, p1) in enumerate(segs):
            d = p1 - p0
            length = float(np.linalg.norm(d))
            h = self.links[i]
            if h is None or abs(length - self._lengths[i]) > RELENGTH_TOL:
                visible = True if h is None else h.visible
                verts, faces = meshes.mesh_arrays(
                    meshes.capsule(length, float(radii[i]), segments=self._segments)
                )
                color = self._color_sent.get(names[i], self.link_colors[i])
                h = self.server.scene.add_mesh_simple(
                    f"/links/{names[i]}", verts, faces, color=color, visible=visible
                )
                self.links[i] = h
                self._lengths[i] = length
            send_pose(h, wxyz_z_to(d[None])[0] if length > 1e-12 else IDENTITY_WXYZ, p0)

    def _pose_urdf(self, q: np.ndarray) -> None:
        for vu, cols, _ in self.urdf.values():
            vu.update_cfg(q[cols])  # type: ignore[attr-defined]

    def _red(self, hit: np.ndarray) -> tuple[str, ...]:
        """Links / obstacles of the colliding pairs (indices into Cell.pair_names)."""
        cell = self.cell
        names = self.link_names
        caps = [p for p in cell.pairs.checked if p.kind == "capsule-capsule"]
        boxes = [p for p in cell.pairs.checked if p.kind == "capsule-box"]
        ordered = caps + boxes
        n_robot_boxes = len(cell.box_extents) - len(cell.obstacles)
        red: set[str] = set()
        for i in hit:
            p = ordered[i]
            red.add(names[p.a])
            if p.kind == "capsule-capsule":
                red.add(names[p.b])
            else:
                j = p.b - cell.n_links - n_robot_boxes
                moving = self.box_names[p.b - cell.n_links] if j < 0 else ""
                red.add(f"obstacle:{cell.obstacles[j].name}" if j >= 0 else moving)
        return tuple(sorted(red))

    def _colour(self, red: tuple[str, ...]) -> None:
        hot = set(red)
        for i, name in enumerate(self.link_names):
            want = palette.COLLIDING if name in hot else self.link_colors[i]
            h = self.links[i]
            if h is not None and self._color_sent.get(name) != want:
                h.color = want
                self._color_sent[name] = want
        for key, h, rest in [
            *((f"obstacle:{n}", h, palette.OBSTACLE) for n, h in self.obstacles.items()),
            *((n, h, palette.TURNTABLE) for n, h in self.boxes.items()),
        ]:
            want = palette.COLLIDING if key in hot else rest
            if self._color_sent.get(key) != want:
                h.color = want
                self._color_sent[key] = want

    def _mark_clearance(self, closest: np.ndarray, clearance: float) -> None:
        a, b = closest
        d = b - a
        length = float(np.linalg.norm(d))
        send_pose(self.clearance_line, wxyz_z_to(d[None])[0] if length > 1e-9 else IDENTITY_WXYZ, a)
        self.clearance_line.scale = (1.0, 1.0, max(length, 1e-6))
        for end, p in zip(self.clearance_ends, closest):
            end.position = p
        self.clearance_label.position = 0.5 * (a + b)
        self.clearance_label.text = f"{clearance / MM:.1f} mm"
