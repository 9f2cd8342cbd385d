"""A trajectory player for the any-cell viewer (:class:`viewer.any_cell.AnyCellView`): a time
slider [s], play / pause, jump to the first collision, and the check's report as text.

Driven from Python too: :meth:`CellPlayer.seek` poses the cell at a time (the view's sliders
follow).
"""

from __future__ import annotations

import threading
import time

import numpy as np

from .any_cell import AnyCellView
from .trajectory_text import report_lines

_FPS = 20.0


class CellPlayer:
    """Plays ``rep.trajectory`` (a :class:`kinematics.trajectory_check.TrajectoryReport` of a
    cell trajectory, :func:`kinematics.cell_trajectory.check_cell_trajectory`) in ``view``."""

    def __init__(self, view: AnyCellView, rep) -> None:
        self.view = view
        self.rep = rep
        self.traj = traj = rep.trajectory
        self.t = float(traj.times[0])
        self._playing = threading.Event()
        self._stop = threading.Event()
        gui = view.server.gui
        t0, t1 = float(traj.times[0]), float(traj.times[-1])
        with gui.add_folder(f"Trajectory: {traj.name}"):
            self.slider = gui.add_slider("t [s]", min=t0, max=t1, step=max((t1 - t0) / 1000, 1e-6),
                                         initial_value=t0)  # fmt: skip
            self.play = gui.add_button("Play / pause")
            self.first = gui.add_button(
                "First collision", disabled=rep.first_collision is None,
                hint="go to the first colliding sample",
            )  # fmt: skip
            self.text = gui.add_markdown("\n\n".join(report_lines(rep)))
        self.slider.on_update(lambda _e: self._to(float(self.slider.value)))
        self.play.on_click(lambda _e: self.toggle())
        self.first.on_click(lambda _e: self.seek_first_collision())
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _to(self, t: float):
        t = min(max(t, float(self.traj.times[0])), float(self.traj.times[-1]))
        self.t = t
        return self.view.set_q(self.traj.at(np.array([t]))[0])

    def seek(self, t: float):
        """Pose the cell at time t [s] (clamped); returns the view's summary."""
        s = self._to(t)
        self.slider.value = self.t  # type: ignore[misc]  # viser setter typing
        return s

    def seek_first_collision(self):
        fc = self.rep.first_collision
        return self.seek(fc.first if fc is not None else float(self.traj.times[0]))

    def toggle(self) -> None:
        if self._playing.is_set():
            self._playing.clear()
        else:
            if self.t >= float(self.traj.times[-1]):
                self.seek(float(self.traj.times[0]))
            self._playing.set()

    def _run(self) -> None:
        last = time.perf_counter()
        while not self._stop.wait(1 / _FPS):
            now = time.perf_counter()
            if self._playing.is_set():
                t = self.t + (now - last)
                self.seek(t)
                if t >= float(self.traj.times[-1]):
                    self._playing.clear()
            last = now

    def close(self) -> None:
        self._stop.set()
