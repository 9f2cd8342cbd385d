"""The trajectory player of the viewer, without a browser: load (Python and the GUI's
Load button), the timeline mark of the first collision, scrubbing to it (links red),
play / pause / step, speed, bad files shown in the panel, ``trajectory view --once``.

Setting a GUI handle's ``.value`` from Python runs its callbacks synchronously, the same
code a browser runs."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from commands.cli import main
from kinematics.config import load_scene
from viewer import palette
from viewer.cell_view import CellView
from viewer.trajectory_view import clearance_curve

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "assets" / "trajectories"


@pytest.fixture(scope="module")
def view(tmp_path_factory):
    v = CellView(load_scene(), port=0, out_dir=tmp_path_factory.mktemp("out"),
                 load_layers=False)  # fmt: skip
    yield v
    v.player.stop()
    v.close()


def red_bodies(view) -> set[str]:
    return {
        body
        for body, parts in view.bodies.items()
        if any(tuple(p.handle.color) == palette.COLLIDING for p in parts)
    }


def test_load_marks_the_first_collision_and_scrubbing_turns_links_red(view):
    rep = view.load_trajectory(EXAMPLES / "through_fig12a.toml")
    pl = view.player
    fc = rep.first_collision
    assert fc is not None and 0.1 < fc.first < 0.3
    assert pl.t == 0.0 and not red_bodies(view)  # starts at t = 0, free
    assert (pl.time.min, pl.time.max) == (0.0, 4.0) and not pl.time.disabled
    assert any(label == "collision" and t == pytest.approx(fc.first) for t, label in pl.time.marks)
    assert f"{fc.first:.4g} s" in pl.collision.content and "leg3–serial1" in pl.collision.content
    assert "COLLISION" in pl.status.content and not pl.goto_collision.disabled
    # scrub with the slider (the callback a browser runs) to the middle: Fig. 12a, red
    pl.time.value = 2.0
    assert view.config.theta1 == pytest.approx(np.radians(30))
    assert {"leg3", "serial1"} <= red_bodies(view)
    assert "leg3–serial1" in view.gui.status.content
    # just before the first collision: free; at it: red
    pl.seek(fc.free_until)
    assert not red_bodies(view)
    pl.goto_collision.value = True  # press "Go to first collision"
    assert pl.t == pytest.approx(fc.first)
    assert {"leg3", "serial1"} <= red_bodies(view)
    # the pose sliders follow the player
    theta1_deg = np.degrees(view.config.theta1)
    assert view.gui.sliders["theta1"].value == pytest.approx(theta1_deg, abs=1e-5)


def test_step_play_pause_and_speed(view):
    pl = view.player
    view.load_trajectory(EXAMPLES / "free_motion.toml")
    assert pl.goto_collision.disabled and "No collision" in pl.collision.content
    pl.step_forward.value = True
    assert pl.t == pytest.approx(pl.step_size) and pl.step_size == pytest.approx(4.5 / 200)
    pl.step_back.value = True
    pl.step_back.value = True  # clamped at the start
    assert pl.t == 0.0
    pl.speed.value = "4×"
    pl.play.value = True
    deadline = time.time() + 10
    while pl.t < 0.5 and time.time() < deadline:
        time.sleep(0.02)
    assert pl.playing and pl.t >= 0.5
    pl.pause.value = True
    assert not pl.playing
    t_paused = pl.t
    time.sleep(0.15)
    assert pl.t == t_paused  # stays paused
    assert view.config.theta1 == pytest.approx(pl.trajectory.configuration(pl.t).theta1)
    # playing at the end starts over; it stops by itself at the end
    pl.seek(4.45)
    pl.start()
    deadline = time.time() + 10
    while pl.playing and time.time() < deadline:
        time.sleep(0.02)
    assert not pl.playing and pl.t == 4.5


def test_bad_file_is_shown_not_raised_from_the_gui(view, tmp_path):
    pl = view.player
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,z_mm\n0,500\n0,500\n")
    pl.path.value = str(bad)
    pl.load_button.value = True  # press Load: the error goes to the panel
    assert "Cannot load" in pl.status.content and "line 3" in pl.status.content
    with pytest.raises(Exception, match="line 3"):
        view.load_trajectory(bad)
    pl.path.value = str(EXAMPLES / "lambda_swing.csv")
    pl.load_button.value = True
    assert pl.trajectory is not None and pl.trajectory.name == "lambda swing"
    assert pl.report.first_collision is not None


def test_clearance_plot_keeps_minima(view):
    rep = view.load_trajectory(EXAMPLES / "through_fig12a.toml")
    t, c = clearance_curve(rep, n=20)
    assert len(t) <= 20 and (np.diff(t) > 0).all()
    assert c.min() == pytest.approx(rep.min_clearance * 1e3)
    assert view.player.plot.visible
    full_t, _ = clearance_curve(rep, n=10**6)
    assert len(full_t) == rep.n_samples


def test_trajectory_view_once(capsys):
    code = main(["trajectory", "view", str(EXAMPLES / "through_fig12a.toml"), "--port", "0",
                 "--once"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "COLLISION at t = 0.167" in out and "colliding pairs (1): leg3–serial1" in out


def test_clearance_plot_has_a_seconds_axis_and_a_cursor_at_the_current_time(view):
    pl = view.player
    pl.load(EXAMPLES / "through_fig12a.toml")
    assert pl.plot.scales["x"]["time"] is False  # seconds, not clock time
    assert [a["label"] for a in pl.plot.axes] == ["t [s]", "clearance [mm]"]
    for t in (0.0, 1.3, 2.0, 4.0):
        pl.seek(t)
        ts, cs, now = (np.asarray(a) for a in pl.plot.data)
        assert np.array_equal(now, cs)  # the dot sits on the curve
        (k,) = pl.plot.series[2]["points"]["filter"]
        assert abs(ts[k] - t) == pytest.approx(np.abs(ts - t).min())
