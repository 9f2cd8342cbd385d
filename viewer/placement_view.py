"""The placement map in the viewer (problem 2): for every λ of a map, one point cloud of
coloured squares on the floor at the serial platform positions (x_s, y_s) — safe green,
collision possible amber, areas intersecting red. The cloud of the λ nearest the current λ
slider is the one shown, so moving λ only toggles visibility (no geometry is resent).

The map comes from a file written by ``multirobot placement --map`` or is computed on
request (button, progress bar) from the shipped covering layers.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from kinematics.params import DEG, MM

if TYPE_CHECKING:
    from .cell_view import CellView, ViewSummary

log = logging.getLogger(__name__)

#: the map's distance index reaches this many voxels past the safety threshold
MAP_MARGIN_VOXELS = 4
MARKER = (30, 30, 40)  # the current placement
COLORS = np.array([[214, 39, 40], [255, 191, 0], [44, 160, 44]], dtype=np.uint8)


def marker_radius(scene) -> float:
    """Radius [m] of the current-placement ring: 1.2 × the half diagonal of the arm's
    square column, so that the ring shows around it seen from above."""
    from .cell_view import COLUMN_HALF_WIDTH

    return max(0.03, 1.2 * math.sqrt(2.0) * COLUMN_HALF_WIDTH * scene.serial.link_diameter)


def default_map_path(view: CellView) -> Path:
    return view.out_dir / f"placement_map_{view.scene.name}.npz"


class PlacementMapView:
    """A placement-map layer with its GUI folder ("Placement map").

    Attributes:
        data: the loaded map (see :func:`coverings.placement.load_map`) or None.
        clouds: one point-cloud handle per λ of the map.
        toggle (checkbox), compute (button), progress, status (markdown).
    """

    def __init__(self, view: CellView, *, step_mm: float = 50.0, lambda_step_deg: float = 30.0):
        self.view = view
        self.step = step_mm * MM
        self.lam_step = lambda_step_deg * DEG
        self.data: dict | None = None
        self.clouds: list = []
        self.shown = -1
        self._worker: threading.Thread | None = None
        self._checker: Any = None  # coverings.placement.PlacementChecker, built on first compute
        self.seconds = math.nan  # how long the last compute took [s]
        gui = view.server.gui
        with gui.add_folder("Placement map", expand_by_default=False):
            self.toggle = gui.add_checkbox("Show placement map", initial_value=False)
            self.compute = gui.add_button("Compute placement map")
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.status = gui.add_markdown("No map loaded.")
            self.legend = gui.add_html(
                "<div style='font-size:0.8em'>"
                + " &nbsp; ".join(f"{_swatch(COLORS[k])} {label}" for k, label in
                                  ((2, "safe"), (1, "collision possible"), (0, "intersect")))
                + " &nbsp; ◯ current placement (ring)</div>",
                visible=False,
            )  # fmt: skip
        # the current placement (x_s, y_s) on the map: a dark ring of constant screen width
        # around the arm's column (a disc would hide under the column, seen from above)
        self.marker_radius = marker_radius(view.scene)
        t = np.linspace(0.0, 2.0 * math.pi, 49)
        ring = self.marker_radius * np.stack([np.cos(t), np.sin(t), np.zeros_like(t)], -1)
        self.marker = view.server.scene.add_line_segments(
            "/placement_map/current", np.stack([ring[:-1], ring[1:]], 1).astype(np.float32),
            MARKER, thickness=4.0, thickness_units="screen",
            position=(view.config.x_s, view.config.y_s, view.floor_z + 0.004), visible=False,
        )  # fmt: skip
        self.toggle.on_update(lambda _: self._select())
        self.compute.on_click(lambda _: self.compute_map(background=True))
        view.add_update_listener(self._on_update)
        path = default_map_path(view)
        if path.exists():
            try:
                self.load(path)
            except ValueError as exc:  # CoveringFileError: missing / damaged / edited / stale
                log.warning("%s", exc)
                self.status.content = f"Placement map unavailable: {exc}"

    # ------------------------------------------------------------------ API

    def load(self, path: str | Path) -> None:
        """Show a map file written by ``multirobot placement --map``; a missing, damaged,
        edited or stale file raises :class:`coverings.npz_file.CoveringFileError`."""
        from coverings.placement import load_map

        if Path(path).name.startswith("placement_proof_map"):  # the certified map
            from coverings.placement_proof_map import load_proof_map

            self.attach(load_proof_map(path, self.view.scene))
            return
        self.attach(load_map(path, self.view.scene))

    def attach(self, data: dict) -> None:
        """Draw a map (dict as returned by :func:`coverings.placement.load_map`)."""
        for c in self.clouds:
            c.remove()
        self.clouds = []
        xs, ys, lams, ver = data["x"], data["y"], data["lam"], data["verdict"]
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        z = self.view.floor_z + 0.002
        pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], -1).astype(np.float32)
        size = float(min(np.diff(xs).min() if len(xs) > 1 else 0.05,
                         np.diff(ys).min() if len(ys) > 1 else 0.05)) * 0.9  # fmt: skip
        for a in range(len(lams)):
            self.clouds.append(
                self.view.server.scene.add_point_cloud(
                    f"/placement_map/lambda_{a}",
                    points=pts,
                    colors=COLORS[ver[a].ravel()],
                    point_size=size,
                    point_shape="square",
                    precision="float32",
                    visible=False,
                )  # fmt: skip
            )
        self.data = data
        self.shown = -1
        counts = [int((ver == k).sum()) for k in range(3)]
        if "lower_bound" in data:  # the proven map (codes: intersect 0, undecided 1, safe 2)
            self.status.content = (
                f"Proven map, {ver.size} placements at λ = "
                + ", ".join(f"{math.degrees(v):.0f}°" for v in lams)
                + f": green **proven safe {counts[2]}**, amber undecided {counts[1]}, red "
                f"proven intersect {counts[0]} (radii sum "
                f"{data['meta']['radii_sum'] / MM:.1f} mm). Colour shown for the λ nearest "
                "the λ slider."
            )
            self._select()
            return
        self.status.content = (
            f"{ver.size} placements at λ = "
            + ", ".join(f"{math.degrees(v):.0f}°" for v in lams)
            + f": **safe {counts[2]}**, possible {counts[1]}, intersect {counts[0]} "
            f"(threshold {data['meta']['threshold'] / MM:.1f} mm). Colour shown for the λ "
            "nearest the λ slider."
        )
        self._select()

    def compute_map(self, *, background: bool = False) -> None:
        """Compute the map from the shipped layers (grid from the scene's placement ranges).

        Verdicts only: the tripod area is indexed to just past the safety threshold (Δ
        beyond it is reported as +inf, i.e. safe), the layers already loaded by the view
        are reused, and the checker is kept for the next click. Progress (step, λ,
        placements done, seconds) goes to the progress bar and the status line."""

        def work():
            from coverings.placement import classify_map

            t0 = time.perf_counter()
            try:
                self.progress.value = 0.0
                self.progress.visible = True
                pc = self._checker_for_map(t0)
                if pc is None:
                    return
                sc = self.view.scene
                pr = sc.placement_ranges
                xs = np.arange(pr.x_range[0], pr.x_range[1] + 1e-9, self.step)
                ys = np.arange(pr.y_range[0], pr.y_range[1] + 1e-9, self.step)
                lams = np.arange(pr.lam_range[0], pr.lam_range[1] - 1e-9, self.lam_step)
                n = len(xs) * len(ys) * len(lams)

                def prog(f, msg):
                    self.progress.value = 10.0 + 90.0 * f
                    self.status.content = (
                        f"Computing placement map: {msg}, {round(f * n):,} of {n:,} "
                        f"placements ({time.perf_counter() - t0:.1f} s)"
                    )

                d = pc.map(xs, ys, lams, progress=prog)
                self.attach({
                    "x": xs, "y": ys, "lam": lams, "distance": d,
                    "verdict": classify_map(d, pc.threshold),
                    "meta": {"threshold": pc.threshold, "scene": sc.name},
                })  # fmt: skip
                self.seconds = time.perf_counter() - t0
                self.status.content += f" Computed in {self.seconds:.1f} s."
                self.toggle.value = True
            except Exception as exc:  # noqa: BLE001 - shown in the panel, never a crash
                log.exception("placement map failed")
                self.status.content = f"Placement map failed: {exc}"
            finally:
                self.progress.visible = False

        if background:
            self._worker = threading.Thread(target=work, daemon=True)
            self._worker.start()
        else:
            work()

    def _checker_for_map(self, t0: float):
        """The PlacementChecker of the map (built once; None if layers are missing)."""
        from coverings.placement import PlacementChecker, placement_areas, threshold
        from coverings.store import load_layers

        if self._checker is not None:
            return self._checker
        sc = self.view.scene
        need = ["tripod_area", "serial_area"]
        layers = {k: v for k, v in self.view.layers.layers.items() if k in need}
        if len(layers) < len(need):
            self.status.content = "Computing placement map: loading layers…"
            layers, problems = load_layers(sc, names=need)
            if problems:
                self.status.content = "Cannot compute: " + "; ".join(problems.values())
                return None
        self.progress.value = 5.0  # type: ignore[misc]  # viser setter typing
        self.status.content = (
            f"Computing placement map: indexing the tripod area ({time.perf_counter() - t0:.1f} s)"
        )
        tri, ser = placement_areas(sc, layers)
        margin = threshold(sc, tri.delta) + MAP_MARGIN_VOXELS * tri.delta
        self._checker = PlacementChecker(sc, tri, ser, margin=margin)
        return self._checker

    # ------------------------------------------------------------------ per update

    def _on_update(self, summary: ViewSummary) -> None:
        self._select()
        if self.shown >= 0:
            c = summary.config
            self.marker.position = (c.x_s, c.y_s, self.view.floor_z + 0.004)

    def _select(self) -> None:
        if self.data is None or not self.clouds:
            return
        lams = self.data["lam"]
        lam = self.view.config.lam
        diff = np.abs((lams - lam + math.pi) % (2 * math.pi) - math.pi)
        want = int(np.argmin(diff)) if self.toggle.value else -1
        if want == self.shown:
            return
        for a, c in enumerate(self.clouds):
            c.visible = a == want
        self.shown = want
        self.marker.visible = self.legend.visible = want >= 0
        if want >= 0:
            c = self.view.config
            self.marker.position = (c.x_s, c.y_s, self.view.floor_z + 0.004)


def _swatch(rgb) -> str:
    r, g, b = (int(v) for v in rgb)
    return (
        f"<span style='display:inline-block;width:0.8em;height:0.8em;"
        f"background:rgb({r},{g},{b});vertical-align:middle'></span>"
    )
