"""The GUI panel of :class:`viewer.any_cell.AnyCellView`: one folder per robot with a slider
per joint (deg for revolute, mm for prismatic joints; ranges from the scene), the named-pose
dropdown over all robots' joints (the paper viewer's entries :data:`viewer.gui.SCENE_POSE`
and :data:`viewer.gui.CUSTOM`), display toggles and the interference read-out."""

from __future__ import annotations

import logging
import threading
from typing import TYPE_CHECKING

import numpy as np
import viser

from kinematics.params import MM

from .gui import CUSTOM, SCENE_POSE, set_content

if TYPE_CHECKING:
    from .any_cell import AnyCellView, CellSummary

log = logging.getLogger(__name__)
STEP = {"rad": 0.5, "m": 1.0}  # slider step in ° / mm


def _edge(v: float) -> float:
    return round(float(v), 6)


class AnyCellGui:
    """Handles of every control.

    Attributes:
        sliders: one per joint of the cell, in :attr:`Cell.joints` order (° or mm).
        poses: named-pose dropdown; reset: back to the start pose.
        show_meshes, show_capsules: checkboxes (URDF visual meshes / capsule overlay).
        status: markdown — colliding pairs, minimum clearance; problems: GUI-side issues.
    """

    def __init__(self, view: AnyCellView) -> None:
        from .any_cell import edge_factor, joint_label

        self.view = view
        cf = view.cf
        gui = view.server.gui
        self._guard = threading.local()
        self._factor = np.array([edge_factor(cf, k) for k in range(cf.cell.dof)])
        self.folders: dict[str, viser.GuiFolderHandle] = {}
        with gui.add_folder("Poses"):
            self.poses = gui.add_dropdown(
                "Named pose", [SCENE_POSE, *(p.name for p in cf.poses), CUSTOM],
                initial_value=SCENE_POSE,
                hint="picking a pose again re-applies it; (custom): the sliders left it",
            )  # fmt: skip
            self.reset = gui.add_button("Reset pose", hint="back to the start pose")
        self.poses.on_update(self._on_pose_selected)
        self.reset.on_click(self._on_reset)
        self.sliders: list[viser.GuiSliderHandle[float]] = []
        k = 0
        qs = [view.home, *(p.q for p in cf.poses)]
        for robot in cf.cell.robots:
            self.folders[robot.name] = folder = gui.add_folder(robot.name)
            with folder:
                for j in robot.joints:
                    f = self._factor[k]
                    lo = min([j.lower, *(q[k] for q in qs)]) / f
                    hi = max([j.upper, *(q[k] for q in qs)]) / f
                    s = gui.add_slider(joint_label(cf, k), min=_edge(lo), max=_edge(hi),
                                       step=STEP[j.unit],
                                       initial_value=_edge(view.q[k] / f))  # fmt: skip
                    s.on_update(self._on_slider)
                    self.sliders.append(s)
                    k += 1
        with gui.add_folder("Display"):
            has_urdf = bool(view.urdf)
            self.show_meshes = gui.add_checkbox("URDF visual meshes", has_urdf,
                                                disabled=not has_urdf)  # fmt: skip
            self.show_capsules = gui.add_checkbox("Capsules (overlay)", True)
        self.show_meshes.on_update(lambda _e: view.show_urdf(bool(self.show_meshes.value)))
        self.show_capsules.on_update(lambda _e: view.show_capsules(bool(self.show_capsules.value)))
        with gui.add_folder("Interference"):
            self.status = gui.add_markdown("")
            self.problems = gui.add_markdown(
                "\n\n".join(f"**Problem:** {p}" for p in view.problems)
            )
        view.add_update_listener(self.show)

    @property
    def _syncing(self) -> bool:
        return getattr(self._guard, "on", False)

    def _on_reset(self, _event) -> None:
        self.view.reset()

    def _on_slider(self, _event) -> None:
        if not self._syncing:
            self.view.follow_sliders()

    def _on_pose_selected(self, event) -> None:
        if self._syncing:
            return
        name = event.target.value
        if name == SCENE_POSE:
            self.view.reset()
        elif name == CUSTOM:  # not a pose to go to: the dropdown names the sliders' pose
            if self.view.last is not None:
                self.show(self.view.last)
        else:
            self.view.set_named_pose(name)

    def slider_q(self, q: np.ndarray) -> np.ndarray:
        """q with every joint whose slider shows another (rounded) value replaced by it."""
        out = np.array(q, dtype=np.float64)
        for k, s in enumerate(self.sliders):
            v = float(s.value)
            if v != _edge(q[k] / self._factor[k]):
                out[k] = v * self._factor[k]
        return out

    def sync(self, q: np.ndarray) -> None:
        """Show q on the sliders without triggering their callbacks."""
        self._guard.on = True
        try:
            for k, s in enumerate(self.sliders):
                v = _edge(q[k] / self._factor[k])
                s.min = min(s.min, v)
                s.max = max(s.max, v)
                s.value = v  # type: ignore[misc]
        finally:
            self._guard.on = False

    def pose_name(self, q: np.ndarray) -> str:
        """Dropdown entry for q: a named pose equal to it in the sliders' rounding, else
        :data:`SCENE_POSE` for the start pose, else :data:`CUSTOM`."""

        def same(other) -> bool:
            a = np.round(np.asarray(q) / self._factor, 6)
            b = np.round(np.asarray(other) / self._factor, 6)
            return bool(np.all(np.abs(a - b) <= 1e-6))

        match = next((p.name for p in self.view.cf.poses if same(p.q)), None)
        return match or (SCENE_POSE if same(self.view.home) else CUSTOM)

    def show(self, s: CellSummary) -> None:
        name = self.pose_name(s.q)
        if self.poses.value != name:
            self._guard.on = True
            try:
                self.poses.value = name  # type: ignore[misc]
            finally:
                self._guard.on = False
        lines = []
        if s.colliding:
            lines.append(f"**Collision: {len(s.colliding)} pair(s)**\n")
            lines += [f"- {n}: {c / MM:.1f} mm" for n, c in zip(s.colliding, s.colliding_clearance)]
            lines.append("")
        else:
            lines.append("**No collision**\n")
        lines.append(f"Minimum clearance: **{s.min_clearance / MM:.1f} mm** ({s.min_pair})")
        set_content(self.status, "\n".join(lines))
