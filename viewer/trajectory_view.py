"""Trajectory player of :class:`viewer.cell_view.CellView`: a "Trajectory" GUI folder.

Features: a file path box and Load (the file is validated and checked once, with the
certificate of :func:`kinematics.trajectory_check.check_trajectory`); a time slider [s] with the
first collision marked; Play / Pause / Step; a speed choice; "Go to first collision"; the
check's summary; a uPlot of the clearance [mm] over time. Callbacks only move the cell
(:meth:`CellView.set_pose`, so colliding links turn red as they pass); the check runs at
load time. From Python: ``view.load_trajectory(path)``, ``view.player.seek(t)``,
``.play()``, ``.pause()``, ``.step(+1)``.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import viser.uplot as uplot

from kinematics.config import ASSETS
from kinematics.motion_bounds import MotionBounds, motion_bounds
from kinematics.params import MM, ConfigError
from kinematics.trajectory import Trajectory, load_trajectory
from kinematics.trajectory_check import TrajectoryReport, check_trajectory

from .trajectory_text import report_lines

if TYPE_CHECKING:
    from .cell_view import CellView

log = logging.getLogger(__name__)

SPEEDS = {"0.1×": 0.1, "0.25×": 0.25, "0.5×": 0.5, "1×": 1.0, "2×": 2.0, "4×": 4.0}
FPS = 25.0  # frames per second while playing
STEPS = 200  # slider / step resolution: the duration in this many steps
PLOT_POINTS = 800  # clearance curve: at most this many points (minimum per bin)
DEFAULT_FILE = ASSETS / "trajectories" / "through_fig12a.toml"


def clearance_curve(rep: TrajectoryReport, n: int = PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], clearance [mm]) of the checked samples, reduced to ≤ n points by keeping
    the minimum of each time bin (a collision never disappears from the plot)."""
    t, c = rep.certificate.t, rep.certificate.clearance / MM
    if len(t) <= n:
        return t.copy(), c.copy()
    edges = np.linspace(t[0], t[-1], n + 1)
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, n - 1)
    order = np.lexsort((c, k))
    first = np.flatnonzero(np.diff(np.concatenate([[-1], k[order]])))
    sel = np.sort(order[first])
    return t[sel], c[sel]


def plot_series(cursor: int) -> tuple:
    """uPlot series of the clearance plot: t [s], the clearance curve, and "now" — the
    same values drawn only as one dot, at sample ``cursor`` (the current time): moving
    the cursor resends this small tuple, not the curve."""
    return (
        uplot.Series(label="t [s]"),
        uplot.Series(label="clearance [mm]", stroke="#c0392b", width=1.5),
        uplot.Series(label="now", stroke="rgba(0,0,0,0)", width=0,
                     points=uplot.Series_Points(show=True, size=10, fill="#1f3b73",
                                                stroke="#1f3b73", filter=(cursor,))),
    )  # fmt: skip


class TrajectoryPlayer:
    """The panel and the playback state (handles are attributes, for tests and scripts).

    Attributes:
        trajectory, report: the loaded trajectory and its check (None before loading).
        time: the time slider [s]; play, pause, step_back, step_forward, goto_collision:
            buttons; speed: dropdown; path: the file text box; load_button; status,
            collision: markdown; plot: the clearance uPlot.
    """

    def __init__(self, view: CellView) -> None:
        self.view = view
        self.trajectory: Trajectory | None = None
        self.report: TrajectoryReport | None = None
        self.t = 0.0
        self._bounds: MotionBounds | None = None  # the scene's Lipschitz bounds, at first load
        self._playing = threading.Event()
        self._thread: threading.Thread | None = None
        self._seeking = threading.local()
        gui = view.server.gui
        folder = gui.add_folder("Trajectory", expand_by_default=False)
        view.gui.folders["Trajectory"] = folder
        with folder:
            self.path = gui.add_text("File", initial_value=str(DEFAULT_FILE))
            self.load_button = gui.add_button("Load and check", hint=".toml or .csv")
            self.status = gui.add_markdown("No trajectory loaded.")
            self.time = gui.add_slider("t [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0,
                                       disabled=True)  # fmt: skip
            self.play = gui.add_button("Play", disabled=True)
            self.pause = gui.add_button("Pause", disabled=True)
            self.step_back = gui.add_button("◀ Step", disabled=True)
            self.step_forward = gui.add_button("Step ▶", disabled=True)
            self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="1×")
            self.collision = gui.add_markdown("")
            self.goto_collision = gui.add_button("Go to first collision", disabled=True)
            # x in seconds (not uPlot's default clock time); a dot marks the current time
            self.plot = gui.add_uplot(
                data=(np.zeros(2), np.zeros(2), np.zeros(2)),
                series=plot_series(0),
                scales={"x": uplot.Scale(time=False)},
                axes=(uplot.Axis(label="t [s]"), uplot.Axis(label="clearance [mm]")),
                title="Clearance over time", aspect=1.6, visible=False,
            )  # fmt: skip
            self._curve: tuple[np.ndarray, np.ndarray] | None = None
            self._cursor = -1  # index of the curve sample the dot is on
        self.load_button.on_click(self._on_load)
        self.time.on_update(self._on_time)
        self.play.on_click(lambda _e: self.start())
        self.pause.on_click(lambda _e: self.stop())
        self.step_back.on_click(lambda _e: self.step(-1))
        self.step_forward.on_click(lambda _e: self.step(+1))
        self.goto_collision.on_click(lambda _e: self.seek_first_collision())

    # ------------------------------------------------------------------ Python API

    @property
    def playing(self) -> bool:
        return self._playing.is_set()

    @property
    def step_size(self) -> float:
        """One step of the Step buttons and the slider [s]."""
        return self.trajectory.duration / STEPS if self.trajectory else 0.01

    def load(self, path: str | Path) -> TrajectoryReport:
        """Read, validate and check a trajectory file, then show its start. Raises
        ConfigError on a bad file (the GUI's Load button shows it instead)."""
        self.stop()
        traj = load_trajectory(path, self.view.scene)  # always in range: the check needs it
        if self._bounds is None:
            self._bounds = motion_bounds(self.view.model)
        rep = check_trajectory(self.view.scene, traj, bounds=self._bounds)
        self.trajectory, self.report = traj, rep
        self.path.value = str(path)  # type: ignore[misc]  # viser setter typing
        t0, t1 = float(traj.times[0]), float(traj.times[-1])
        marks: list[tuple[float, str]] = [(t0, f"{t0:g}"), (t1, f"{t1:g}")]
        fc = rep.first_collision
        if fc is not None:
            marks.append((fc.first, "collision"))
        with self.view.server.atomic():
            self.time.min, self.time.max = t0, t1
            self.time.step = self.step_size
            self.time.marks = tuple(marks)  # type: ignore[attr-defined]
            for h in (self.time, self.play, self.pause, self.step_back, self.step_forward):
                h.disabled = False
            self.goto_collision.disabled = fc is None
            self.collision.content = (
                f"**First collision at t = {fc.first:.4g} s**: {', '.join(fc.pairs)}"
                if fc else "**No collision** along the trajectory"
            )  # fmt: skip
            self.status.content = "  \n".join(report_lines(rep))
            self._curve = clearance_curve(rep)
            self._cursor = -1
            self.plot.visible = True
        self.seek(t0)
        return rep

    def seek(self, t: float):
        """Show the cell at time t [s] (clamped); returns the view's summary."""
        if self.trajectory is None:
            raise RuntimeError("no trajectory loaded")
        tr = self.trajectory
        self.t = float(min(max(t, tr.times[0]), tr.times[-1]))
        self._seeking.on = True
        try:
            self.time.value = self.t  # type: ignore[misc]
        finally:
            self._seeking.on = False
        summary = self.view.set_pose(tr.configuration(self.t))
        self._move_cursor(self.t)
        return summary

    def _move_cursor(self, t: float) -> None:
        """Put the plot's dot on the curve sample nearest t (sent only when it moves)."""
        if self._curve is None:
            return
        ts, cs = self._curve
        k = int(np.clip(np.searchsorted(ts, t), 0, len(ts) - 1))
        if k > 0 and t - ts[k - 1] < ts[k] - t:
            k -= 1
        if k == self._cursor:
            return
        with self.view.server.atomic():
            if self._cursor < 0:  # first show of this curve
                self.plot.data = (ts, cs, cs)
            self.plot.series = plot_series(k)
        self._cursor = k

    def seek_first_collision(self):
        """Jump to the first colliding sample (None if the motion is free)."""
        fc = self.report.first_collision if self.report else None
        return None if fc is None else self.seek(fc.first)

    def step(self, n: int = 1):
        """Pause and move by n steps (:attr:`step_size`)."""
        self.stop()
        return self.seek(self.t + n * self.step_size)

    def start(self) -> None:
        """Play from the current time (from the start if at the end) in a thread."""
        if self.trajectory is None or self.playing:
            return
        if self.t >= self.trajectory.times[-1]:
            self.seek(self.trajectory.times[0])
        self._playing.set()
        self._thread = threading.Thread(target=self._run, name="trajectory-player", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Pause (returns once the playing thread has stopped)."""
        self._playing.clear()
        th = self._thread
        if th is not None and th is not threading.current_thread():
            th.join(timeout=2.0)
        self._thread = None

    # ------------------------------------------------------------------ internals

    def _run(self) -> None:
        last = time.perf_counter()
        end = float(self.trajectory.times[-1]) if self.trajectory else 0.0
        while self._playing.is_set():
            now = time.perf_counter()
            t = self.t + (now - last) * SPEEDS.get(self.speed.value, 1.0)
            last = now
            try:
                self.seek(min(t, end))
            except Exception:  # a dead player must not kill the viewer
                log.exception("trajectory playback failed")
                break
            if t >= end:
                break
            time.sleep(max(0.0, 1.0 / FPS - (time.perf_counter() - now)))
        self._playing.clear()

    def _on_time(self, event) -> None:
        if getattr(self._seeking, "on", False) or self.trajectory is None:
            return
        self.seek(float(event.target.value))

    def _on_load(self, _event) -> None:
        try:
            self.load(self.path.value.strip())
        except ConfigError as exc:  # shown in the panel, never a dead GUI
            self.status.content = f"**Cannot load:** {exc}"
