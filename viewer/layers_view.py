"""Covering layers in the viewer: one point cloud per layer part (inner, boundary) under the
node of the layer's frame, a visibility toggle per layer (all off at start), a legend, the
list of missing / stale / damaged files, and a Recompute button with a progress bar.

Loading never blocks start-up for long: :meth:`LayersView.load` can run in a thread. Clouds
above :data:`MAX_POINTS` points are subsampled for display (the legend says so).
"""

from __future__ import annotations

import importlib
import logging
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from coverings.store import LAYERS, Layer, layer_path, load_layers, save_layer

from . import palette

if TYPE_CHECKING:
    from .cell_view import CellView

log = logging.getLogger(__name__)

#: Most points drawn per layer (inner + boundary together).
MAX_POINTS = 300_000
_PARENT = {"frame1": "/frame1", "frame0": "", "serial": "/serial_frame"}


def display_points(layer: Layer, limit: int = MAX_POINTS, seed: int = 0):
    """(inner (n, 3), boundary (m, 3), total) voxel centres [m], subsampled together to at
    most ``limit`` points (same fraction of each part, fixed seed)."""
    parts = [layer.inner.to_points(), layer.boundary.to_points()]
    total = sum(len(p) for p in parts)
    if total <= limit:
        return parts[0], parts[1], total
    rng = np.random.default_rng(seed)
    frac = limit / total
    out = []
    for p in parts:
        k = int(round(len(p) * frac))
        out.append(p[np.sort(rng.choice(len(p), size=k, replace=False))] if k else p[:0])
    return out[0], out[1], total


def problem_kind(reason: str) -> str:
    """'missing' | 'stale' | 'damaged' from a :func:`coverings.store.load_layers` reason."""
    if "missing" in reason:
        return "missing"
    if "stale" in reason or "schema version" in reason:
        return "stale"
    return "damaged"


class LayersView:
    """Layer clouds and their panel.

    Attributes:
        layers: name -> attached Layer.
        problems: name -> why it is not shown (missing / stale / damaged file, or error).
        clouds: name -> (inner cloud, boundary cloud) handles.
        toggles: name -> visibility checkbox.
        legend (html), status (markdown), recompute (button), progress (progress bar).
    """

    def __init__(self, view: CellView, directory: str | Path | None = None) -> None:
        self.view = view
        self.directory = directory
        self.layers: dict[str, Layer] = {}
        self.problems: dict[str, str] = {}
        self.clouds: dict[str, tuple] = {}
        self.shown: dict[str, tuple[int, int]] = {}  # drawn points, total voxels
        self.toggles: dict = {}
        self._meshes: dict[str, dict] = {}  # name -> export surfaces (visible_meshes)
        self.note = ""  # transient status line (loading, progress message, errors)
        self._lock = threading.RLock()
        self._worker: threading.Thread | None = None  # the last recompute
        self._done = True
        self._gui: Any = None  # viser GuiApi once the panel is built
        self._folder: Any = None

    # ------------------------------------------------------------------ panel

    def build_panel(self, gui, folder) -> None:
        """Add the layer controls (call inside ``folder``)."""
        self._gui, self._folder = gui, folder
        for name in LAYERS:
            self._add_toggle(name)
        self.legend = gui.add_html("")
        self.status = gui.add_markdown("")
        self.recompute = gui.add_button("Recompute missing layers", disabled=True)
        self.progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        self.recompute.on_click(lambda _: self.recompute_layers(background=True))
        self._refresh()

    def _add_toggle(self, name: str) -> None:
        label = name.replace("_", " ")
        cb = self._gui.add_checkbox(label, False, disabled=True, hint=f"show layer {name}")

        @cb.on_update
        def _(event) -> None:
            self.set_visible(name, bool(event.target.value))

        self.toggles[name] = cb

    def _refresh(self) -> None:
        """Rewrite legend, status and button state."""
        if self._gui is None:
            return
        rows = []
        for name, (n_drawn, total) in self.shown.items():
            inner, bound = palette.layer_colors(name)
            lay = self.layers[name]
            sub = f" — showing {n_drawn:,} of {total:,} points" if n_drawn < total else ""
            rows.append(
                f"<div>{_swatch(inner)} inner {_swatch(bound)} boundary &nbsp;<b>{name}</b> "
                f"({lay.inner.count:,} + {lay.boundary.count:,} voxels, "
                f"δ = {lay.delta * 1e3:g} mm, {lay.frame}){sub}</div>"
            )
        self.legend.content = (
            "<div style='font-size:0.8em'>" + "".join(rows) + "</div>" if rows else ""
        )
        lines = []
        by_kind: dict[str, list[str]] = {}
        for name, reason in sorted(self.problems.items()):
            by_kind.setdefault(problem_kind(reason), []).append(name)
        for kind in ("missing", "stale", "damaged"):
            if kind in by_kind:
                lines.append(f"**{kind.capitalize()}:** " + ", ".join(by_kind[kind]))
        if self.note:
            lines.append(self.note)
        self.status.content = "\n\n".join(lines) if lines else "All layers loaded."
        busy = self._busy()
        self.recompute.disabled = busy or not self.problems
        for name, cb in self.toggles.items():
            cb.disabled = name not in self.layers

    def _busy(self) -> bool:
        """A recompute is running (its last step counts as finished)."""
        return self._worker is not None and not self._done and self._worker.is_alive()

    # ------------------------------------------------------------------ layers

    def load(self, directory: str | Path | None = None, *, background: bool = False):
        """Read the scene's layers from ``directory`` (None: the scene's default one)."""
        if directory is not None:
            self.directory = directory

        def work():
            layers, problems = load_layers(self.view.scene, self.directory)
            with self._lock:
                self.problems = {k: v for k, v in problems.items() if k not in self.layers}
                for layer in layers.values():
                    self.attach(layer)
                self.note = ""
                self._refresh()
            return layers, problems

        if not background:
            return work()
        self.note = "Loading layers…"
        self._refresh()
        t = threading.Thread(target=work, name="layers-load", daemon=True)
        t.start()
        return t

    def attach(self, layer: Layer, *, visible: bool = False) -> None:
        """Draw ``layer`` (replacing a layer of the same name) under its frame's node."""
        if layer.frame not in _PARENT:
            raise ValueError(f"layer {layer.name!r}: unknown frame {layer.frame!r}")
        inner_pts, bound_pts, total = display_points(layer)
        scene = self.view.server.scene
        inner_rgb, bound_rgb = palette.layer_colors(layer.name)
        base = f"{_PARENT[layer.frame]}/layers/{layer.name}"
        with self._lock:
            for h in self.clouds.pop(layer.name, ()):
                h.remove()
            self._meshes.pop(layer.name, None)
            clouds = tuple(
                scene.add_point_cloud(
                    f"{base}/{part}", pts.astype(np.float32), rgb,
                    point_size=float(layer.delta), point_shape="square",
                    precision="float32", visible=visible,
                )  # fmt: skip
                for part, pts, rgb in (("inner", inner_pts, inner_rgb),
                                       ("boundary", bound_pts, bound_rgb))
            )  # fmt: skip
            self.clouds[layer.name] = clouds
            self.layers[layer.name] = layer
            self.shown[layer.name] = (len(inner_pts) + len(bound_pts), total)
            self.problems.pop(layer.name, None)
            if self._gui is not None and layer.name not in self.toggles:
                with self._folder:
                    self._add_toggle(layer.name)
            if layer.name in self.toggles:
                self.toggles[layer.name].value = visible
            self._refresh()
        if total > len(inner_pts) + len(bound_pts):
            log.info("layer %s: drawing %d of %d voxels", layer.name,
                     len(inner_pts) + len(bound_pts), total)  # fmt: skip

    def visible_meshes(self) -> dict[str, tuple[Layer, dict[str, tuple[Any, tuple]]]]:
        """name -> (layer, {"inner" | "boundary": (trimesh surface [m, layer frame], rgb)})
        of every shown layer, for the exports (surfaces built once per layer)."""
        from coverings.export import voxel_mesh

        out = {}
        with self._lock:
            for name, clouds in self.clouds.items():
                if not any(h.visible for h in clouds):
                    continue
                layer = self.layers[name]
                if name not in self._meshes:
                    rgb = palette.layer_colors(name)
                    self._meshes[name] = {
                        kind: (voxel_mesh(vox, separate_pinches=True), rgb[k])
                        for k, (kind, vox) in enumerate((("inner", layer.inner),
                                                         ("boundary", layer.boundary)))
                        if not vox.is_empty
                    }  # fmt: skip
                out[name] = (layer, self._meshes[name])
        return out

    def set_visible(self, name: str, visible: bool) -> None:
        """Show or hide both parts of a layer (also ticks its checkbox)."""
        with self._lock:
            for h in self.clouds.get(name, ()):
                h.visible = visible
            cb = self.toggles.get(name)
            if cb is not None and cb.value != visible:
                cb.value = visible

    # ------------------------------------------------------------------ recompute

    def recompute_layers(self, names=None, *, background: bool = True):
        """Compute ``names`` (default: the missing / stale / damaged ones) with
        :func:`coverings.layers.compute_layers`, save them to the layer directory and show
        them. Progress goes to the progress bar; errors to the panel."""
        names = sorted(names or self.problems or LAYERS)
        if self._busy():
            log.warning("a recompute is already running")
            return self._worker

        def progress(fraction: float, message: str) -> None:
            if self._gui is not None:
                self.progress.value = float(np.clip(100.0 * fraction, 0.0, 100.0))
            self.note = f"Recomputing: {message} ({100 * fraction:.0f} %)"
            self._refresh()

        def work():
            scene = self.view.scene
            try:
                mod = importlib.import_module("coverings.layers")
                computed = mod.compute_layers(scene, names, progress=progress)
                for name, layer in computed.items():
                    if name in LAYERS:
                        save_layer(layer, layer_path(scene, name, self.directory), scene)
                    self.attach(layer)
                self.note = f"Recomputed {', '.join(sorted(computed))}."
            except Exception as exc:  # reported in the panel; the viewer keeps running
                log.exception("recompute failed")
                self.note = f"**Recompute failed:** {type(exc).__name__}: {exc}"
            finally:
                self._done = True
                if self._gui is not None:
                    self.progress.visible = False
                self._refresh()

        if self._gui is not None:
            self.progress.value = 0.0
            self.progress.visible = True
        self.note = f"Recomputing {', '.join(names)}…"
        self._done = False
        if not background:
            self._worker = threading.current_thread()
            work()
            return None
        self._worker = threading.Thread(target=work, name="layers-recompute", daemon=True)
        self._refresh()
        self._worker.start()
        return self._worker


def _swatch(rgb) -> str:
    return (
        f"<span style='display:inline-block;width:0.8em;height:0.8em;"
        f"background:{palette.css(rgb)};vertical-align:middle'></span>"
    )
