"""The cell in a viser scene, driven from Python or from the GUI (which uses this API).

:class:`CellView` owns the viser server, the scene graph, the current configuration and
the interference update. Scripted use::

    from viewer.cell_view import CellView
    view = CellView("assets/scenes/paper.toml", port=0)
    view.set_named_pose("Fig. 12b: no intersection")
    summary = view.set_pose(theta1=0.6)          # SI: metres, radians
    print(summary.text())
    view.export_glb()                            # -> out/<scene>_<time>.glb
    view.serve()                                 # block until Ctrl-C

Scene graph (names)::

    /floor                          ground grid (static)
    /obstacles/<name>               obstacle boxes (frame 0, static)
    /frame1                         turntable frame, posed from φ (eq. 18)
    /frame1/turntable, /frame1/base_plate, /frame1/layers/<layer>/{inner,boundary}
    /serial_frame                   the arm's plane frame, posed from x_s, y_s, λ
    /serial_frame/column, /serial_frame/layers/<layer>/...
    /layers/<layer>/...             frame-0 (φ-swept) layers
    /links/<link>                   capsules posed every update from link_segments
    /links/leg<i>_outer, _inner     the telescoping legs (see viewer.meshes)
    /platform_plate                 the moving platform
    /frame1/turntable_outline       red wire box, shown while the turntable collides
    /clearance/{line,screen_line,a,b,label}  the least-clearance pair's closest points
    /picked                         the name of the last clicked body
    /placement_map/...              the placement map and the current placement (marker)

Updates send only poses (and the axial scale of stretched legs), colours, opacity,
visibility and text — geometry is sent once.

Extending (trajectory player, placement map): add a GUI folder with
``view.server.gui.add_folder(...)``, drive the pose with :meth:`CellView.set_pose` from a
callback or a thread, and react to every update with :meth:`CellView.add_update_listener`;
floor-level layers go under ``"/"`` at height :attr:`CellView.floor_z`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numba
import numpy as np
import viser

from kinematics.config import load_scene
from kinematics.interference import check_detail, link_segments, warm_up
from kinematics.limits import LEG_LONG, LEG_SHORT, tripod_limits
from kinematics.model import LINK_NAMES, N_LINKS, CellModel
from kinematics.params import MM, Q_FIELDS, Configuration, Scene, to_edge_units
from kinematics.serial import serial_frame_pose
from kinematics.tripod import frame1_transform, tripod_points

from . import meshes, palette
from .poses import (
    IDENTITY_WXYZ,
    frame_from_points,
    send_pose,
    transform,
    wxyz_from_matrix,
    wxyz_z_to,
)

log = logging.getLogger(__name__)

#: Frames a part (or a layer) can hang from; "world" = frame 0.
FRAMES = ("world", "frame1", "serial")
_FRAME_NODE = {"world": "", "frame1": "/frame1", "serial": "/serial_frame"}
_LAYER_FRAME = {"frame0": "world", "frame1": "frame1", "serial": "serial"}  # layer -> FRAMES
_N_LEGS = 3
COLUMN_HALF_WIDTH = 1.5  # the arm's pedestal column: half width in link diameters
#: camera presets: name -> direction from the cell's centre to the camera (frame 0)
CAMERA_PRESETS = {
    "fit": (-0.75, -1.0, 0.55),
    "top": (0.0, -0.2, 1.0),  # (a little off the vertical: the camera keeps +z up)
    "front": (-1.0, 0.0, 0.0),
    "side": (0.0, -1.0, 0.0),
}


def body_title(body: str) -> str:
    """A body's name as shown on a click: 'leg3', 'serial1', 'turntable', 'obstacle wall'."""
    return body.replace("obstacle:", "obstacle ")


@dataclass
class Part:
    """One displayed solid: its manifold3d geometry, viser handle and parent frame."""

    name: str
    solid: object  # manifold3d.Manifold in the part's local frame
    handle: viser.MeshHandle
    frame: str  # one of FRAMES
    color: tuple[int, int, int]  # resting colour


@dataclass(frozen=True)
class ViewSummary:
    """What one update found (SI inside; :meth:`text` in mm)."""

    config: Configuration
    colliding: tuple[str, ...]  # names of the colliding pairs
    colliding_clearance: tuple[float, ...]  # their clearances [m] (≤ 0)
    min_clearance: float  # [m], negative = overlap (≥ -radius vs a box: not a depth)
    min_pair: str
    closest: np.ndarray  # (2, 3) closest points of min_pair in frame 0 [m]
    limits_ok: bool
    limit_messages: tuple[str, ...]
    legs: np.ndarray  # (3,) leg lengths [m]
    tool_point: np.ndarray  # (3,) O' in frame 0 [m]
    red: tuple[str, ...]  # bodies drawn red (link names, "turntable", "obstacle:<n>")
    seconds: float = 0.0  # server-side time of the update

    @property
    def collides(self) -> bool:
        return bool(self.colliding)

    def text(self) -> str:
        """Plain-text summary, mm / deg."""
        pose = ", ".join(f"{f}={to_edge_units(f, getattr(self.config, f)):g}" for f in Q_FIELDS)
        lines = [f"pose: {pose}"]
        if self.colliding:
            lines.append(f"colliding pairs ({len(self.colliding)}): " + ", ".join(self.colliding))
        else:
            lines.append("colliding pairs: none")
        lines.append(f"minimum clearance: {self.min_clearance / MM:.1f} mm ({self.min_pair})")
        if self.limits_ok:
            lines.append("tripod limits: ok")
        else:
            lines.append("tripod limits violated: " + "; ".join(self.limit_messages))
        return "\n".join(lines)


class CellView:
    """Both robots, the turntable, obstacles and layers in a viser server.

    Args:
        scene: a :class:`~kinematics.params.Scene`, a scene file path, or None (the paper's).
        server: an existing ViserServer; else one is started on ``host:port``.
        host: bind address of a new server.
        port: port of a new server (0 = any free port).
        pose: start pose (Configuration or a named pose of the scene); Reset returns to it.
        out_dir: where exports and screenshots are written (created on first use).
        layers_dir: directory of covering layers (None: the scene's default directory).
        load_layers: load the layer files at start-up.
        background_layers: load them in a thread (start-up does not wait for them).
        segments: capsule tessellation (vertices around the circumference).
        range_check: poses outside the scene's ranges (:meth:`Scene.pose_ranges`: joint
            limits, ψ/θ/φ/z ranges, placement ranges) raise ConfigError in
            :meth:`set_pose` (and for the start pose); False allows them (studies beyond
            the limits; the sliders still stop at the ranges). Trajectory files are always
            checked: the certificate's motion bounds hold within the ranges only.
    """

    def __init__(
        self,
        scene: Scene | str | Path | None = None,
        *,
        server: viser.ViserServer | None = None,
        host: str = "127.0.0.1",
        port: int = 8080,
        pose: Configuration | str | None = None,
        out_dir: str | Path = "out",
        layers_dir: str | Path | None = None,
        load_layers: bool = True,
        background_layers: bool = True,
        segments: int = meshes.DEFAULT_SEGMENTS,
        range_check: bool = True,
    ) -> None:
        from .gui import CellGui
        from .layers_view import LayersView
        from .placement_view import PlacementMapView
        from .trajectory_view import TrajectoryPlayer

        self.range_check = range_check
        self.scene = (
            scene if isinstance(scene, Scene) else load_scene(scene, range_check=range_check)
        )
        self.model = CellModel.from_scene(self.scene)
        t0 = time.perf_counter()
        warm_up(self.model, batch=False)  # check_batch compiles with the first trajectory
        tripod_limits(self.scene.tripod, self.scene.pose.as_array()[None, :])
        log.debug("kernels ready in %.2f s", time.perf_counter() - t0)
        if isinstance(pose, str):
            pose = self.scene.pose_named(pose)
        self.home: Configuration = pose or self.scene.pose
        if range_check:
            self.scene.check_pose(self.home, where="start pose")
        self.config: Configuration = self.home
        self.out_dir = Path(out_dir)
        self.server = server or viser.ViserServer(
            host=host, port=port, label=f"multirobot · {self.scene.name}", verbose=False
        )
        self._lock = threading.RLock()
        self._listeners: list[Callable[[ViewSummary], None]] = []
        self._frame_T = {f: np.eye(4) for f in FRAMES}
        self._frame_key: dict[str, tuple[float, ...]] = {}  # fields each frame was posed for
        self._clearance_sent = np.full((2, 3), np.nan)
        self._stretch_sent = np.ones(_N_LEGS)  # axial scale of each leg's two parts
        self._color_sent: dict[str, tuple[int, int, int]] = {}
        self.parts: dict[str, Part] = {}
        self.bodies: dict[str, list[Part]] = {}  # body name -> parts drawn for it
        self.last: ViewSummary | None = None
        self._stop: threading.Event | None = None
        self._build_scene(segments)
        self.layers = LayersView(self, layers_dir)
        self.gui = CellGui(self)
        self.player = TrajectoryPlayer(self)  # the "Trajectory" folder
        self.placement_map = PlacementMapView(self)  # the "Placement map" folder
        self.update()
        if load_layers:
            self.layers.load(layers_dir, background=background_layers)

    # ------------------------------------------------------------------ public API

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}/"

    def add_update_listener(self, fn: Callable[[ViewSummary], None]) -> None:
        """Call ``fn(summary)`` after every update (GUI panels, players, recorders)."""
        self._listeners.append(fn)

    def set_pose(
        self,
        config: Configuration | None = None,
        /,
        *,
        range_check: bool | None = None,
        **fields: float,
    ) -> ViewSummary:
        """Move to ``config`` (default: the current one) with ``fields`` replaced (SI),
        sync the sliders and update (one atomic message batch: clients never see the
        sliders of one pose with the links of another). A pose outside the scene's ranges
        raises ConfigError (naming the field, its unit and the range) and changes nothing,
        unless ``range_check`` (default: the view's) is False."""
        with self._lock, self.server.atomic():
            cfg = config if config is not None else self.config
            if fields:
                cfg = cfg.replace(**fields)
            if self.range_check if range_check is None else range_check:
                self.scene.check_pose(cfg)
            self.config = cfg
            self.gui.sync(cfg)
            return self.update()

    def follow_sliders(self) -> ViewSummary | None:
        """Move to the pose the GUI sliders show (what a slider callback calls).

        The sliders are read under the view's lock, *inside* the update: a burst of
        browser input whose callbacks run late or out of order in viser's thread pool
        always ends with the newest slider values applied. Nothing is written back to the
        sliders (that would overwrite values the browser sent in the meantime). Returns
        None when the sliders already show the current pose (a stale callback)."""
        with self._lock:
            cfg = self.gui.slider_config(self.config)
            if cfg == self.config and self.last is not None:
                return None
            self.config = cfg
            return self.update()

    def set_named_pose(self, name: str | int) -> ViewSummary:
        """Move to a named pose of the scene (its name or its index in ``scene.poses``)."""
        cfg = (
            self.scene.poses[name].config if isinstance(name, int) else self.scene.pose_named(name)
        )
        return self.set_pose(cfg)

    def reset(self) -> ViewSummary:
        """Back to the start pose."""
        return self.set_pose(self.home)

    def load_trajectory(self, path: str | Path):
        """Load, validate and check a trajectory file into the player; returns its report."""
        return self.player.load(path)

    def load_layers(self, directory: str | Path | None = None, *, background: bool = False):
        """Load covering layers from ``directory``; returns (layers, problems) or, with
        ``background``, the loading thread."""
        return self.layers.load(directory, background=background)

    def attach_layer(self, layer, *, visible: bool = False) -> None:
        """Show a :class:`coverings.store.Layer` under the node of its frame."""
        self.layers.attach(layer, visible=visible)

    def update(self) -> ViewSummary:
        """Interference, limits and link poses of the current configuration -> scene.

        Poses, colours and every listener's GUI text go out as one atomic batch (one
        wake-up of viser's event loop; a client never shows half an update)."""
        with self._lock, self.server.atomic():
            t0 = time.perf_counter()
            q = self.config.as_array()[None, :]
            # one pose: a single thread (waking numba's pool costs more than the work and
            # competes with viser's event loop on a small machine)
            threads = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                rep = check_detail(self.model, q)[0]
                lim = tripod_limits(self.scene.tripod, q)
                seg = link_segments(self.model, q)[0]
            finally:
                numba.set_num_threads(threads)
            self._pose_frames()
            self._pose_links(seg)
            red = self._colour(rep.colliding, int(lim.flags[0]))
            imin = rep.min_index
            if np.isfinite(rep.closest[imin]).all():
                self._mark_clearance(rep.closest[imin], float(rep.clearance[imin]))
            notes = tuple(lim.explain(0, self.scene.tripod))
            if not np.isfinite(seg).all():
                c = self.config
                notes = (
                    f"kinematics undefined at ψ = {to_edge_units('psi', c.psi):g}°, "
                    f"θ = {to_edge_units('theta', c.theta):g}° (α of eq. 1 is 0/0); "
                    "links left where they were",
                ) + notes
            summary = ViewSummary(
                config=self.config,
                colliding=tuple(rep.names[p] for p in rep.colliding),
                colliding_clearance=tuple(float(rep.clearance[p]) for p in rep.colliding),
                min_clearance=float(rep.clearance[imin]),
                min_pair=rep.names[imin],
                closest=rep.closest[imin].copy(),
                limits_ok=bool(lim.ok[0] and np.isfinite(seg).all()),
                limit_messages=notes,
                legs=lim.legs[0].copy(),
                tool_point=seg[LINK_NAMES.index("tool"), 1].copy(),
                red=red,
            )
            for fn in self._listeners:
                fn(summary)
            summary = replace(summary, seconds=time.perf_counter() - t0)
            self.last = summary
            return summary

    def export_glb(self, path: str | Path | None = None) -> Path:
        """Write the cell at the current pose as GLB (metres)."""
        from . import export  # trimesh: imported on first export, not at start-up

        with self._lock:
            sc = export.cell_scene(self._placed_parts())
        return export.write_glb(sc, path or self._out_path("glb"))

    def export_stl(self, path: str | Path | None = None) -> Path:
        """Write the cell at the current pose as one STL (millimetres)."""
        from . import export

        with self._lock:
            sc = export.cell_scene(self._placed_parts())
        return export.write_stl_mm(sc, path or self._out_path("stl"))

    def screenshot(
        self, path: str | Path | None = None, *, client=None, height: int = 600, width: int = 900
    ) -> Path:
        """Render the 3-D canvas of a connected browser (``client`` or the first one) to PNG.

        Raises RuntimeError when no browser is connected (rendering happens there).
        """
        if client is None:
            clients = list(self.server.get_clients().values())
            if not clients:
                raise RuntimeError("no browser connected: a screenshot is rendered by the client")
            client = clients[0]
        image = client.get_render(height=height, width=width, transport_format="png", timeout=60)
        from . import export

        return export.write_png(image, path or self._out_path("png"))

    def serve(self) -> None:
        """Block until Ctrl-C (or :meth:`close` from another thread), then stop."""
        self._stop = threading.Event()
        log.info("serving %s", self.url)
        try:
            while not self._stop.wait(0.5):
                pass
        except KeyboardInterrupt:
            log.info("interrupted")
        finally:
            self.server.stop()

    def close(self) -> None:
        """Stop the server (also ends :meth:`serve`)."""
        if self._stop is not None:
            self._stop.set()
        else:
            self.server.stop()

    # ------------------------------------------------------------------ scene building

    def _add_part(self, name: str, solid, frame: str, color, **kw) -> Part:
        verts, faces = meshes.mesh_arrays(solid)
        node = f"{_FRAME_NODE[frame]}/{name}" if frame != "world" else f"/{name}"
        handle = self.server.scene.add_mesh_simple(node, verts, faces, color=color, **kw)
        part = Part(name, solid, handle, frame, tuple(color))
        self.parts[name] = part
        return part

    def _build_scene(self, segments: int) -> None:
        sc, scene = self.server.scene, self.scene
        tp, ss = scene.tripod, scene.serial
        sc.set_up_direction("+z")
        # no HDRI: deterministic lighting, and much faster first frame in software WebGL
        sc.configure_environment_map(hdri=None)
        sc.add_light_ambient("/lights/ambient", intensity=0.9)
        sc.add_light_directional("/lights/key", intensity=1.6, wxyz=(0.88, 0.28, -0.36, 0.1))
        self.frames = {
            "frame1": sc.add_frame("/frame1", show_axes=False),
            "serial": sc.add_frame("/serial_frame", show_axes=False),
        }
        seg0 = link_segments(self.model, self.home.as_array()[None, :])[0]
        self.floor_z = self._floor_height()
        sc.add_grid(
            "/floor", 4.0, 4.0, cell_size=0.1, section_size=0.5, position=(0.0, 0.0, self.floor_z)
        )
        # links: fixed-length capsules; legs: two telescoping capsules each
        self.leg_part_length = meshes.telescope_length(tp.leg_min, tp.leg_max)
        for i, name in enumerate(LINK_NAMES):
            radius = float(self.model.radii[i])
            if i < _N_LEGS:
                solid = meshes.capsule(self.leg_part_length, radius, segments=segments)
                outer = self._add_part(f"links/{name}_outer", solid, "world", palette.LEG_OUTER)
                inner = self._add_part(f"links/{name}_inner", solid, "world", palette.LEG_INNER)
                self.bodies[name] = [outer, inner]
            else:
                length = float(np.linalg.norm(seg0[i, 1] - seg0[i, 0]))
                solid = meshes.capsule(length, radius, segments=segments)
                color = palette.link_color(name)
                self.bodies[name] = [self._add_part(f"links/{name}", solid, "world", color)]
        # plates: the base triangle in frame 1, the platform triangle in frame 2 (from the
        # kinematics' own D_i, E_i at ψ = θ = 0, where frame 2 is frame 1 shifted by O)
        pts1 = tripod_points(np.array([[tp.leg_min, 0.0, 0.0, 0.0]]), tp.platform_radius,
                             tp.base_radius, tp.tool_offset)[0, 0]  # fmt: skip
        d_xy, e_xy = pts1[0:3, :2], pts1[3:6, :2] - pts1[6, :2]
        t_plate = 0.5 * tp.link_diameter
        self._add_part("base_plate", meshes.prism(d_xy, 0.0, 0.4 * t_plate), "frame1",
                       palette.PLATE)  # fmt: skip
        self._add_part("platform_plate", meshes.prism(e_xy, -t_plate / 2, t_plate / 2), "world",
                       palette.PLATE)  # fmt: skip
        lo, hi = scene.turntable.box_frame1()
        table = meshes.box(lo, hi)
        self.bodies["turntable"] = [self._add_part("turntable", table, "frame1", palette.TURNTABLE)]
        # colliding, the turntable turns see-through red with a red wire outline (a solid
        # red slab would hide the arm that hits it)
        self.outlines: dict[str, viser.MeshHandle] = {}
        verts, faces = meshes.mesh_arrays(table)
        self.outlines["turntable"] = sc.add_mesh_simple(
            "/frame1/turntable_outline", verts, faces, color=palette.COLLIDING, wireframe=True,
            visible=False, cast_shadow=False,
        )  # fmt: skip
        for b in scene.obstacles:
            part = self._add_part(f"obstacles/{b.name}", meshes.box(b.lo, b.hi), "world",
                                  palette.OBSTACLE)  # fmt: skip
            self.bodies[f"obstacle:{b.name}"] = [part]
        # the serial arm's pedestal: a column from the floor to just under A'
        top = -float(self.model.radii[N_LINKS - 1])
        bottom = self.floor_z - ss.base_height
        if bottom < top - 1e-3:
            w = COLUMN_HALF_WIDTH * ss.link_diameter
            self._add_part("column", meshes.box((-w, -w, bottom), (w, w, top)), "serial",
                           palette.COLUMN)  # fmt: skip
        # least-clearance marker: a unit cylinder along +z, posed and stretched (scale z)
        # (plus a line of constant screen width along it and a length label, so it stays
        # visible when zoomed out)
        r = 0.25 * tp.link_diameter
        verts, faces = meshes.mesh_arrays(meshes.rod(1.0, 0.45 * r, segments=12))
        self.clearance_line = sc.add_mesh_simple(
            "/clearance/line", verts, faces, color=palette.CLEARANCE, cast_shadow=False
        )
        self.clearance_screen_line = sc.add_line_segments(
            "/clearance/screen_line", np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]]),
            palette.CLEARANCE, thickness=3.0, thickness_units="screen",
        )  # fmt: skip
        self.clearance_label = sc.add_label(
            "/clearance/label", "", anchor="bottom-left", font_screen_scale=0.9
        )
        self.clearance_ends = [
            sc.add_icosphere(f"/clearance/{k}", radius=r, color=palette.CLEARANCE) for k in "ab"
        ]
        # a clicked body shows its name next to the pointer (viser 1.1 has no hover events)
        self.picked_label = sc.add_label("/picked", "", anchor="bottom-center", visible=False)
        self.picked: str | None = None
        for body, parts in self.bodies.items():
            for part in parts:
                part.handle.on_click(self._pick_callback(body))
        self._set_camera(seg0)
        # parts posed every update, in the row order of _pose_links
        self._moving = [p for name in LINK_NAMES for p in self.bodies[name]]
        self._moving.append(self.parts["platform_plate"])
        self._sent = np.full((len(self._moving), 7), np.nan)

    def _floor_height(self) -> float:
        """A floor below everything: the turntable over its φ range, A', obstacles."""
        tp, tt = self.scene.tripod, self.scene.turntable
        lo, hi = tt.box_frame1()
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])  # fmt: skip
        zs = [self.scene.serial.base_height - 0.1]
        for phi in np.linspace(*tp.phi_range, 7):
            rot, t = frame1_transform(float(phi), tp.base_offset_x, tp.base_offset_y)
            zs.append(float((corners @ rot.T + t)[:, 2].min()))
        zs += [b.lo[2] for b in self.scene.obstacles]
        return float(np.floor(min(zs) * 10.0) / 10.0)

    def _set_camera(self, seg0: np.ndarray) -> None:
        position, look_at = self.camera_pose("fit", seg0)
        cam = self.server.initial_camera
        cam.look_at = tuple(look_at)
        cam.position = tuple(position)
        cam.up = (0.0, 0.0, 1.0)

    def camera_pose(self, preset: str, seg: np.ndarray | None = None):
        """(position, look_at) [m, frame 0] of a camera preset framing the cell (links at
        ``seg`` (13, 2, 3), default: the current pose, and the turntable).

        Presets (:data:`CAMERA_PRESETS`): "fit" — from the side the tripod's platform and
        the serial arm face (-x0), a little above; "top" — from above; "front" — along
        +x0; "side" — along +y0."""
        if preset not in CAMERA_PRESETS:
            raise ValueError(f"camera preset must be one of {CAMERA_PRESETS}, got {preset!r}")
        if seg is None:
            seg = link_segments(self.model, self.config.as_array()[None, :])[0]
        pts = [seg.reshape(-1, 3)]
        lo, hi = self.scene.turntable.box_frame1()
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])  # fmt: skip
        pts.append(corners @ self._frame_T["frame1"][:3, :3].T + self._frame_T["frame1"][:3, 3])
        p = np.concatenate(pts)
        p = p[np.isfinite(p).all(axis=1)]
        lo, hi = p.min(0), p.max(0)
        centre = 0.5 * (lo + hi)
        size = float(np.linalg.norm(hi - lo))
        view_dir = np.array(CAMERA_PRESETS[preset], dtype=np.float64)
        return centre + 0.95 * size * view_dir / np.linalg.norm(view_dir), centre

    def _pick_callback(self, body: str):
        def cb(event) -> None:
            self.pick(body, event.ray_origin, event.ray_direction)

        return cb

    def pick(self, body: str, ray_origin, ray_direction) -> None:
        """Show ``body``'s name where the pointer ray passes nearest to the body's centre
        (a click in the browser calls this; a second click on it hides the name)."""
        if body == self.picked and self.picked_label.visible:
            self.picked_label.visible = False
            return
        part = self.bodies[body][0]
        h = part.handle
        T = self._frame_T[part.frame] @ transform(h.wxyz, h.position)
        verts = meshes.mesh_arrays(part.solid)[0]
        centre = T[:3, :3] @ (0.5 * (verts.min(0) + verts.max(0))) + T[:3, 3]
        o = np.asarray(ray_origin, float)
        d = np.asarray(ray_direction, float)
        d /= np.linalg.norm(d)
        with self.server.atomic():
            self.picked_label.text = body_title(body)
            self.picked_label.position = o + max(float((centre - o) @ d), 0.0) * d
            self.picked_label.visible = True
        self.picked = body

    def set_camera(self, preset: str, client=None) -> None:
        """Move the camera of ``client`` (default: every connected client) to a preset."""
        position, look_at = self.camera_pose(preset)
        clients = [client] if client is not None else self.server.get_clients().values()
        for c in clients:
            with c.atomic():  # position first: viser moves look_at along with it
                c.camera.up_direction = (0.0, 0.0, 1.0)
                c.camera.position = tuple(position)
                c.camera.look_at = tuple(look_at)

    # ------------------------------------------------------------------ per update

    def _pose_frames(self) -> None:
        """Pose frame 1 (from φ) and the serial plane frame (x_s, y_s, λ); each only when
        its own fields changed."""
        c, tp, ss = self.config, self.scene.tripod, self.scene.serial
        for name, key, pose in (
            ("frame1", (c.phi,), lambda: frame1_transform(c.phi, tp.base_offset_x,
                                                          tp.base_offset_y)),
            ("serial", (c.x_s, c.y_s, c.lam), lambda: serial_frame_pose(ss, c.x_s, c.y_s,
                                                                        c.lam)),
        ):  # fmt: skip
            if self._frame_key.get(name) == key:
                continue
            rot, t = pose()
            wxyz = wxyz_from_matrix(rot)
            send_pose(self.frames[name], wxyz, t)
            self._frame_T[name] = transform(wxyz, t)
            self._frame_key[name] = key

    def _pose_links(self, seg: np.ndarray) -> None:
        """seg (13, 2, 3): capsule axes in frame 0 (link_segments). Sends only the poses
        that changed (a serial-arm slider moves no tripod link)."""
        wxyz = wxyz_z_to(seg[:, 1] - seg[:, 0])
        # a leg longer than both parts together is drawn stretched (one strained leg, no
        # gap): each part scaled along its axis to half the leg
        stretch = meshes.telescope_stretch(seg[:_N_LEGS, 0], seg[:_N_LEGS, 1],
                                           self.leg_part_length)  # fmt: skip
        tele = meshes.telescope_segments(seg[:_N_LEGS, 0], seg[:_N_LEGS, 1],
                                         self.leg_part_length * stretch[:, None])  # fmt: skip
        ok = np.isfinite(stretch)
        for i in np.flatnonzero(ok & (stretch != self._stretch_sent)):
            for part in self.bodies[LINK_NAMES[i]]:
                part.handle.scale = (1.0, 1.0, float(stretch[i]))
            self._stretch_sent[i] = stretch[i]
        # rows in self._moving order: legs (outer, inner) x 3, other links, platform plate
        pos = np.concatenate([tele[:, :, 0].transpose(1, 0, 2).reshape(-1, 3), seg[_N_LEGS:, 0]])
        rot = np.concatenate([np.repeat(wxyz[:_N_LEGS], 2, axis=0), wxyz[_N_LEGS:]])
        tool, e1 = seg[LINK_NAMES.index("tool")], seg[LINK_NAMES.index("platform12"), 0]
        q, o = frame_from_points(tool[0], e1, tool[1])  # plate: origin O, x to E1, z to O'
        new = np.concatenate([np.hstack([rot, pos]), np.concatenate([q, o])[None, :]])
        stale = ~(np.abs(new - self._sent) <= 1e-12).all(axis=1)  # (NaN = never sent)
        changed = np.flatnonzero(stale & np.isfinite(new).all(axis=1))  # undefined: stay put
        for k in changed:
            send_pose(self._moving[k].handle, new[k, :4], new[k, 4:])
        self._sent[changed] = new[changed]

    def _colour(self, colliding: list[int], flags: int) -> tuple[str, ...]:
        """Red for bodies in a colliding pair, amber for legs out of [l_min, l_max]."""
        red: set[int] = set()
        for p in colliding:
            red.update(int(b) for b in self.model.pairs[p])
        names = self.model.body_names
        for b, name in enumerate(names):
            long_or_short = b < _N_LEGS and flags & ((LEG_SHORT | LEG_LONG) << b)
            for part in self.bodies.get(name, ()):
                if b in red:
                    color = palette.COLLIDING
                elif long_or_short:
                    color = palette.LIMIT
                else:
                    color = part.color
                if self._color_sent.get(part.name) != color:
                    part.handle.color = color
                    self._color_sent[part.name] = color
                    if part.name in self.outlines:  # big bodies: see-through + outlined
                        hit = color == palette.COLLIDING
                        part.handle.opacity = palette.COLLIDING_OPACITY if hit else None
                        self.outlines[part.name].visible = hit
        return tuple(names[b] for b in sorted(red))

    def _mark_clearance(self, closest: np.ndarray, clearance: float) -> None:
        """Marker from closest[0] to closest[1] (2, 3) [m], labelled with the clearance."""
        self.clearance_label.text = f"{clearance / MM:.1f} mm"
        if np.array_equal(closest, self._clearance_sent):
            return
        a, b = closest
        d = b - a
        length = float(np.linalg.norm(d))
        line = self.clearance_line
        for h in (line, self.clearance_screen_line):  # (a node's scale is not its children's)
            send_pose(h, wxyz_z_to(d[None])[0] if length > 1e-9 else IDENTITY_WXYZ, a)
            h.scale = (1.0, 1.0, max(length, 1e-6))
        for end, p in zip(self.clearance_ends, closest):
            end.position = p
        self.clearance_label.position = 0.5 * (a + b)
        self._clearance_sent = closest.copy()

    # ------------------------------------------------------------------ export helpers

    def _placed_parts(self):
        """(name, solid, 4x4 world transform, current colour) of every visible part
        (stretched legs with their axial scale) and of every visible layer (one trimesh
        surface per part, inner / boundary, in its layer's colour)."""
        out = []
        for part in self.parts.values():
            h = part.handle
            if not h.visible:
                continue
            world = self._frame_T[part.frame] @ transform(h.wxyz, h.position)
            world = world @ np.diag([*np.broadcast_to(np.asarray(h.scale, float), 3), 1.0])
            out.append((part.name, part.solid, world, tuple(int(v) for v in h.color)))
        for name, (layer, meshes_) in self.layers.visible_meshes().items():
            world = self._frame_T[_LAYER_FRAME[layer.frame]]
            for kind, (mesh, color) in meshes_.items():
                out.append((f"layers/{name}/{kind}", mesh, world, color))
        return out

    def _out_path(self, ext: str) -> Path:
        """out/<scene>_<date-time>[_<n>].<ext>, reserved (created empty) so that two
        exports in the same second, from any threads, never share a file."""
        stamp = time.strftime("%Y%m%d-%H%M%S")
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for n in range(1, 10_000):
            suffix = "" if n == 1 else f"_{n}"
            path = self.out_dir / f"{self.scene.name}_{stamp}{suffix}.{ext}"
            try:
                path.open("x").close()
            except FileExistsError:
                continue
            return path
        raise RuntimeError(f"no free file name for {stamp} in {self.out_dir}")
