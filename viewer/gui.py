"""The GUI panel of :class:`viewer.cell_view.CellView`: one folder per robot with sliders in
mm / degrees, named poses, the interference read-out, layers, exports.

Every control calls the same public API a script uses (``follow_sliders``, ``set_pose``,
``set_named_pose``, ``reset``, ``export_*``); after each update the view calls
:meth:`CellGui.show`.

No desync: a slider callback reads *all* sliders under the view's lock and writes none of
them back (:meth:`CellView.follow_sliders`); the Python API (``set_pose``) writes the
sliders and updates in one atomic batch; after a pause in browser input every slider is
re-sent to every client (:meth:`CellGui._request_settle`). So after any burst each
client's sliders, the read-out ("Checked pose: …") and the red links show one pose.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import TYPE_CHECKING

import viser

from kinematics.params import MM, Q_FIELDS, Q_UNITS, Configuration, from_edge_units, to_edge_units

from .cell_view import CAMERA_PRESETS

if TYPE_CHECKING:
    from .cell_view import CellView, ViewSummary

log = logging.getLogger(__name__)

#: (folder, fields) in display order
GROUPS = (
    ("Tripod", ("z", "psi", "theta", "phi")),
    ("Serial arm", ("theta1", "theta2", "theta3")),
    ("Placement", ("x_s", "y_s", "lam")),
)
SYMBOLS = {
    "z": "z", "psi": "ψ", "theta": "θ", "phi": "φ",
    "theta1": "θ1", "theta2": "θ2", "theta3": "θ3",
    "x_s": "x_s", "y_s": "y_s", "lam": "λ",
}  # fmt: skip
UNIT_SIGN = {"mm": "mm", "deg": "°"}
STEP = {"mm": 1.0, "deg": 0.5}
SCENE_POSE = "(start pose)"
CUSTOM = "(custom)"  # the dropdown's entry once the sliders leave every named pose
SETTLE_S = 0.3  # [s] of quiet after browser input before sliders are re-sent to all
#: viser 1.1 draws a slider's min / max labels (its default marks, kept inside the track's
#: ends) at 0.6 rem in light grey (8.9 px, contrast 3.3:1 on white); this page-wide style
#: makes them 0.7 rem dark grey (contrast > 7:1). Explicit ``marks`` would lose the inside
#: alignment of the end labels, so the style is what changes.
SLIDER_STYLE = (
    "<style>.mantine-Slider-markLabel{font-size:0.7rem !important;"
    "color:#3d4248 !important;white-space:nowrap}</style>"
)


def slider_label(field: str) -> str:
    """'z [mm]', 'ψ [°]', ... — the label a slider shows (and tests look for)."""
    return f"{SYMBOLS[field]} [{UNIT_SIGN[Q_UNITS[Q_FIELDS.index(field)]]}]"


def edge_value(field: str, si: float) -> float:
    """SI -> mm / deg for a slider, rounded to 1e-6 (30.000000000000004° shows as 30)."""
    return round(to_edge_units(field, si), 6)


def pose_text(cfg: Configuration) -> str:
    """'z 500 mm, ψ 0°, …' — the pose the interference read-out was computed for, in the
    sliders' units and rounding (a user can compare it with the sliders)."""
    return ", ".join(
        f"{SYMBOLS[f]} {edge_value(f, getattr(cfg, f)):g}"
        f"{' mm' if Q_UNITS[Q_FIELDS.index(f)] == 'mm' else '°'}"
        for f in Q_FIELDS
    )


def slider_ranges(view: CellView) -> dict[str, tuple[float, float]]:
    """Slider limits (SI): the scene's pose ranges (:meth:`Scene.pose_ranges`), widened to
    contain every named pose (which lie outside them only with ``range_check=False``)."""
    sc = view.scene
    r = {f: (lo, hi) for f, (lo, hi, _) in zip(Q_FIELDS, sc.pose_ranges(), strict=True)}
    for cfg in [view.home, sc.pose, *(p.config for p in sc.poses)]:
        for f in Q_FIELDS:
            v = getattr(cfg, f)
            lo, hi = r[f]
            r[f] = (min(lo, v), max(hi, v))
    return r


def set_content(markdown, text: str) -> None:
    """Set a markdown element's text unless it already shows it (viser parses markdown on
    every assignment)."""
    if markdown.content != text:
        markdown.content = text


def resend_value(handle) -> None:
    """Send a GUI input's current value to every client, even if unchanged (viser's
    setter skips unchanged values; this queues the same message it would send)."""
    from viser._messages import GuiUpdateMessage  # viser 1.1: no public "force" API

    impl = handle._impl
    impl.gui_api._websock_interface.queue_message(
        GuiUpdateMessage(impl.uuid, {"value": impl.value})
    )


class CellGui:
    """Handles of every control (for tests and extensions).

    Attributes:
        sliders: field name (:data:`Q_FIELDS`) -> slider, in mm or degrees.
        poses: dropdown of the scene's named poses; reset: back to the start pose.
        status: markdown — colliding pairs, minimum clearance, tripod limits.
        readout: markdown — leg lengths, O' position.
        export_glb, export_stl, screenshot: buttons; export_status: markdown.
        folders: folder name -> folder handle (add controls with ``with gui.folders[..]:``).
    """

    def __init__(self, view: CellView) -> None:
        self.view = view
        gui = view.server.gui
        self._guard = threading.local()
        self._settle_lock = threading.Lock()
        self._settle_timer: threading.Timer | None = None
        self._last_input = 0.0
        self._named_for: Configuration | None = None  # config the dropdown was set for
        self.sliders: dict[str, viser.GuiSliderHandle[float]] = {}
        self.folders: dict[str, viser.GuiFolderHandle] = {}
        self._ranges = ranges = slider_ranges(view)
        names = [p.name for p in view.scene.poses]
        self.style = gui.add_html(SLIDER_STYLE)  # outside the folders: always mounted

        self.folders["Poses"] = folder = gui.add_folder("Poses")
        with folder:
            self.poses = gui.add_dropdown(
                "Named pose",
                [SCENE_POSE, *names, CUSTOM],
                initial_value=SCENE_POSE,
                hint="picking a pose again re-applies it; (custom): the sliders left it",
            )
            self.reset = gui.add_button("Reset pose", hint="back to the start pose")
        self.poses.on_update(self._on_pose_selected)
        self.reset.on_click(self._on_reset)

        for title, fields in GROUPS:
            self.folders[title] = folder = gui.add_folder(title)
            with folder:
                for f in fields:
                    unit = Q_UNITS[Q_FIELDS.index(f)]
                    lo, hi = (edge_value(f, v) for v in ranges[f])
                    s = gui.add_slider(
                        slider_label(f), min=lo, max=hi, step=STEP[unit],
                        initial_value=edge_value(f, getattr(view.config, f)),
                    )  # fmt: skip
                    s.on_update(self._slider_callback(f))
                    self.sliders[f] = s

        self.folders["Camera"] = folder = gui.add_folder("Camera")
        with folder:
            self.cameras = gui.add_button_group("View", tuple(p.capitalize() for p in
                                                              CAMERA_PRESETS))  # fmt: skip
        self.cameras.on_click(
            lambda e: self.view.set_camera(str(e.target.value).lower(), client=e.client)
        )

        self.folders["Interference"] = folder = gui.add_folder("Interference")
        with folder:
            self.status = gui.add_markdown("")
            self.readout = gui.add_markdown("")

        self.folders["Layers"] = folder = gui.add_folder("Layers")
        with folder:
            view.layers.build_panel(gui, folder)

        self.folders["Export"] = folder = gui.add_folder("Export", expand_by_default=False)
        with folder:
            self.export_glb = gui.add_button("Scene as GLB (m)")
            self.export_stl = gui.add_button("Scene as STL (mm)")
            self.screenshot = gui.add_button("Screenshot (PNG)")
            self.export_status = gui.add_markdown(f"Files go to `{view.out_dir}/`.")
        self.export_glb.on_click(lambda e: self._export(e, "glb"))
        self.export_stl.on_click(lambda e: self._export(e, "stl"))
        self.screenshot.on_click(lambda e: self._export(e, "png"))

        view.add_update_listener(self.show)

    # ------------------------------------------------------------------ GUI -> view

    @property
    def _syncing(self) -> bool:
        return getattr(self._guard, "on", False)

    def _slider_callback(self, f: str):
        def cb(event) -> None:
            if self._syncing:
                return
            # all sliders, read when the view is free: a late callback of a burst applies
            # the newest values, not the one its event carried (see follow_sliders)
            self.view.follow_sliders()
            if event.client_id is not None:
                self._request_settle()

        return cb

    def _request_settle(self) -> None:
        """Re-send every slider's value to every client once browser input has paused for
        :data:`SETTLE_S` (one timer at a time, re-armed while input continues).

        viser forwards a client's slider value to the *other* clients; when two clients
        move the same slider at once, the two forwards cross and each client can end on
        the other's older value, while the server holds the newest. The re-send ends every
        burst with all clients showing the server's sliders."""
        with self._settle_lock:
            self._last_input = time.monotonic()
            if self._settle_timer is None:
                self._arm_settle(SETTLE_S)

    def _arm_settle(self, delay: float) -> None:
        t = threading.Timer(delay, self._settle)
        t.daemon = True
        self._settle_timer = t
        t.start()

    def _settle(self) -> None:
        with self._settle_lock:
            wait = self._last_input + SETTLE_S - time.monotonic()
            if wait > 0:
                self._arm_settle(wait)
                return
            self._settle_timer = None
        with self.view._lock, self.view.server.atomic():
            for s in (*self.sliders.values(), self.poses):
                resend_value(s)

    def slider_config(self, cfg: Configuration) -> Configuration:
        """``cfg`` with every field whose slider shows another value replaced by it (SI).

        Fields whose slider shows ``cfg``'s own rounded value keep their exact value."""
        new = {}
        for f, s in self.sliders.items():
            v = float(s.value)
            if v != edge_value(f, getattr(cfg, f)):
                lo, hi = self._ranges[f]
                # clamped to the SI range: a slider end rounded to 1e-6 mm / deg may lie outside
                new[f] = min(max(from_edge_units(f, v), lo), hi)
        return cfg.replace(**new) if new else cfg

    def _on_reset(self, _event) -> None:
        self.view.reset()

    def _on_pose_selected(self, event) -> None:
        if self._syncing:
            return
        name = event.target.value
        if name == SCENE_POSE:
            self.view.reset()
        elif name == CUSTOM:  # not a pose to go to: show what the sliders are at
            with self.view._lock:
                self._named_for = None
                self._show_pose_name(self.view.config)
        else:
            self.view.set_named_pose(name)

    def _export(self, event, kind: str) -> None:
        view = self.view
        try:
            if kind == "glb":
                path = view.export_glb()
            elif kind == "stl":
                path = view.export_stl()
            else:
                path = view.screenshot(client=event.client)
        except Exception as exc:  # shown in the panel, never a dead GUI
            log.exception("export %s failed", kind)
            self.export_status.content = f"**{kind.upper()} failed:** {exc}"
            return
        if event.client is not None:  # straight to the browser's downloads, then a notice
            event.client.send_file_download(path.name, path.read_bytes(), save_immediately=True)
            event.client.add_notification(
                f"Downloaded {kind.upper()}", path.name, auto_close_seconds=8.0
            )
        self.export_status.content = f"Wrote `{path}`  \n(file name: **{path.name}**)"

    # ------------------------------------------------------------------ view -> GUI

    def sync(self, cfg: Configuration) -> None:
        """Show ``cfg`` on the sliders without triggering their callbacks."""
        self._guard.on = True
        try:
            for f, s in self.sliders.items():
                v = edge_value(f, getattr(cfg, f))
                if v < s.min:
                    s.min = v
                if v > s.max:
                    s.max = v
                s.value = v  # type: ignore[misc]  # viser setter typing
        finally:
            self._guard.on = False

    def pose_name(self, cfg: Configuration) -> str:
        """The dropdown entry for ``cfg``: a named pose it equals (in the sliders' units
        and rounding), else :data:`SCENE_POSE` if it is the start pose, else
        :data:`CUSTOM`."""

        def same(other: Configuration) -> bool:
            return all(
                abs(edge_value(f, getattr(cfg, f)) - edge_value(f, getattr(other, f))) <= 1e-6
                for f in Q_FIELDS
            )

        match = next((p.name for p in self.view.scene.poses if same(p.config)), None)
        if match is None:
            match = SCENE_POSE if same(self.view.home) else CUSTOM
        return match

    def _show_pose_name(self, cfg: Configuration) -> None:
        if cfg is self._named_for:
            return
        self._named_for = cfg
        self._guard.on = True
        try:
            self.poses.value = self.pose_name(cfg)  # type: ignore[misc]
        finally:
            self._guard.on = False

    def show(self, s: ViewSummary) -> None:
        """Refresh the pose dropdown and the interference panel from an update's summary."""
        self._show_pose_name(s.config)
        lines = []
        if s.colliding:
            lines.append(f"**Collision: {len(s.colliding)} pair(s)**\n")
            lines += [f"- {n}: {c / MM:.1f} mm" for n, c in zip(s.colliding, s.colliding_clearance)]
            lines.append("")
        else:
            lines.append("**No collision**\n")
        lines.append(f"Minimum clearance: **{s.min_clearance / MM:.1f} mm** ({s.min_pair})\n")
        if s.limits_ok:
            lines.append("Tripod limits: ok")
        else:
            lines.append("**Tripod cannot take this pose** (drawn anyway):\n")
            lines += [f"- {m}" for m in s.limit_messages]
        set_content(self.status, "\n".join(lines))
        legs = ", ".join(f"{v / MM:.1f}" for v in s.legs)
        tp = ", ".join(f"{v / MM:.1f}" for v in s.tool_point)
        set_content(
            self.readout,
            f"Legs l1, l2, l3: {legs} mm\n\nO' (frame 0): ({tp}) mm\n\n"
            f"Checked pose: {pose_text(s.config)}",
        )
