"""Covering layers in the viewer: one batched mesh per layer part (inner, boundary) under the
node of the layer's frame, a visibility toggle per layer (all off at start), a legend, the
list of missing / stale / edited / damaged files with the reasons, and a Recompute button with
a progress bar. A layer that cannot be used keeps its entry, disabled and labelled
"unavailable (<kind>)", with the reason as its hint; the viewer keeps running.

Every voxel is drawn: each maximal z run of voxels is one box δ × δ × (run length)·δ
(:func:`run_boxes`), instances of one cube mesh — e.g. 769 k voxels of the swept area are
48 k boxes. Loading never blocks start-up for long: :meth:`LayersView.load` can run in a
thread.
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

_PARENT = {"frame1": "/frame1", "frame0": "", "serial": "/serial_frame"}
_CUBE_VERTS = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5)
                        for z in (-0.5, 0.5)], dtype=np.float32)  # fmt: skip
_CUBE_FACES = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                        [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]],
                       dtype=np.uint32)  # fmt: skip


def run_boxes(vox) -> tuple[np.ndarray, np.ndarray]:
    """Every voxel of ``vox``, merged along z: one box per maximal z run.

    Returns (centres (n_runs, 3), sizes (n_runs, 3)) [m]: box r spans voxels k0..k1 of its
    (i, j) column, size (δ, δ, (k1 - k0 + 1)·δ) — together exactly the voxel cubes."""
    d = vox.delta
    if vox.is_empty:
        return np.zeros((0, 3)), np.zeros((0, 3))
    t = vox.runs_table().astype(np.float64)  # [i, j, k0, k1]
    centres = np.column_stack([t[:, 0], t[:, 1], 0.5 * (t[:, 2] + t[:, 3])]) * d
    sizes = np.column_stack([np.full(len(t), d), np.full(len(t), d), (t[:, 3] - t[:, 2] + 1) * d])
    return centres, sizes


#: Problem kinds in the order the panel lists them, with their headings.
KINDS = {
    "missing": "Missing",
    "stale": "Stale",
    "edited": "Edited or damaged",
    "damaged": "Damaged",
}


def problem_detail(reason: str) -> str:
    """A :func:`coverings.store.load_layers` reason without the file's directory
    (``"<dir>/<name>.npz: <what>"`` → ``"<name>.npz: <what>"``)."""
    head, sep, tail = reason.partition(".npz: ")
    return f"{Path(head).name}{sep}{tail}" if sep else reason


def problem_kind(reason: str) -> str:
    """'missing' | 'stale' | 'edited' | 'damaged' from a :func:`coverings.store.load_layers`
    reason: the first word after the file name (the directory may hold any word)."""
    what = reason.partition(".npz: ")[2] or reason
    for kind in ("missing", "stale", "edited"):
        if what.startswith(kind):
            return kind
    return "damaged"


class LayersView:
    """Layer clouds and their panel.

    Attributes:
        layers: name -> attached Layer.
        problems: name -> why it is not shown (missing / stale / edited / damaged file, or
            error).
        clouds: name -> (inner, boundary) batched-mesh handles.
        shown: name -> (voxels drawn, boxes drawn).
        toggles: name -> visibility checkbox.
        rows: name -> its legend line (html, under its toggle); opacity: slider [%];
        legend (html, layers with no toggle), status (markdown), recompute (button),
        progress (progress bar).
    """

    def __init__(self, view: CellView, directory: str | Path | None = None) -> None:
        self.view = view
        self.directory = directory
        self.layers: dict[str, Layer] = {}
        self.problems: dict[str, str] = {}
        self.clouds: dict[str, tuple] = {}
        self.shown: dict[str, tuple[int, int]] = {}  # voxels drawn, boxes drawn
        self.toggles: dict = {}
        self.rows: dict = {}  # name -> legend line (html) under its toggle
        self._opacity: float | None = None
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
        self.opacity = gui.add_slider("Layer opacity [%]", min=10, max=100, step=5,
                                      initial_value=100)  # fmt: skip
        self.opacity.on_update(lambda e: self.set_opacity(float(e.target.value) / 100.0))
        for name in LAYERS:
            self._add_toggle(name)
        self.legend = gui.add_html("")  # layers attached under names not in LAYERS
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
        self.rows[name] = self._gui.add_html("")  # its legend line, right under it

    def legend_row(self, name: str) -> str:
        """One line: swatches, voxel counts and size [mm], boxes drawn, frame."""
        if name not in self.shown:
            return ""
        inner, bound = palette.layer_colors(name)
        lay = self.layers[name]
        return (
            f"<div style='font-size:0.75em;white-space:nowrap;overflow:hidden;"
            f"text-overflow:ellipsis'>{_swatch(inner)} {lay.inner.count:,} inner "
            f"{_swatch(bound)} {lay.boundary.count:,} boundary · {lay.delta * 1e3:g} mm · "
            f"{self.shown[name][1]:,} boxes · {lay.frame}</div>"
        )

    def set_opacity(self, opacity: float) -> None:
        """Opacity (0-1] of every layer's boxes (1: opaque)."""
        with self._lock:
            self._opacity = None if opacity >= 1.0 else float(opacity)
            for handles in self.clouds.values():
                for h in handles:
                    h.opacity = self._opacity

    def _refresh(self) -> None:
        """Rewrite legend, status and button state."""
        if self._gui is None:
            return
        for name, row in self.rows.items():
            text = self.legend_row(name)
            if row.content != text:
                row.content = text
        self.legend.content = "".join(
            f"<div style='font-size:0.75em'><b>{name}</b>: {self.legend_row(name)}</div>"
            for name in self.shown if name not in self.rows
        )  # fmt: skip
        lines = []
        by_kind: dict[str, list[str]] = {}
        for name, reason in sorted(self.problems.items()):
            by_kind.setdefault(problem_kind(reason), []).append(name)
        for kind, heading in KINDS.items():
            if kind in by_kind:
                lines.append(f"**{heading}:** " + ", ".join(by_kind[kind]))
        reasons = [
            f"- {name}: {problem_detail(reason)}"
            for name, reason in sorted(self.problems.items())
            if problem_kind(reason) != "missing"
        ]
        if reasons:
            lines.append("\n".join(reasons))
        if self.note:
            lines.append(self.note)
        self.status.content = "\n\n".join(lines) if lines else "All layers loaded."
        busy = self._busy()
        self.recompute.disabled = busy or not self.problems
        for name, cb in self.toggles.items():
            cb.disabled = name not in self.layers
            label, hint = name.replace("_", " "), f"show layer {name}"
            if name in self.problems:
                reason = self.problems[name]
                label = f"{label} — unavailable ({KINDS[problem_kind(reason)].lower()})"
                hint = f"unavailable: {problem_detail(reason)}"
            if cb.label != label:
                cb.label = label
            if cb.hint != hint:
                cb.hint = hint

    def _busy(self) -> bool:
        """A recompute is running (its last step counts as finished)."""
        return self._worker is not None and not self._done and self._worker.is_alive()

    # ------------------------------------------------------------------ layers

    def load(self, directory: str | Path | None = None, *, background: bool = False):
        """Read the scene's layers from ``directory`` (None: the scene's default one)."""
        if directory is not None:
            self.directory = directory

        def work():
            try:
                layers, problems = load_layers(self.view.scene, self.directory)
            except Exception as exc:  # reported in the panel; the viewer keeps running
                log.exception("loading the layers failed")
                layers, problems = {}, {}
                self.note = f"**Loading layers failed:** {type(exc).__name__}: {exc}"
            else:
                self.note = ""
            with self._lock:
                self.problems = {k: v for k, v in problems.items() if k not in self.layers}
                for layer in layers.values():
                    self.attach(layer)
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
        scene = self.view.server.scene
        inner_rgb, bound_rgb = palette.layer_colors(layer.name)
        base = f"{_PARENT[layer.frame]}/layers/{layer.name}"
        with self._lock:
            for h in self.clouds.pop(layer.name, ()):
                h.remove()
            self._meshes.pop(layer.name, None)
            handles, boxes = [], 0
            for part, vox, rgb in (("inner", layer.inner, inner_rgb),
                                   ("boundary", layer.boundary, bound_rgb)):  # fmt: skip
                centres, sizes = run_boxes(vox)
                boxes += len(centres)
                handles.append(scene.add_batched_meshes_simple(
                    f"{base}/{part}", _CUBE_VERTS, _CUBE_FACES,
                    batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (len(centres), 1)),
                    batched_positions=centres.astype(np.float32),
                    batched_scales=sizes.astype(np.float32), batched_colors=rgb,
                    lod="off", cast_shadow=False, receive_shadow=False, visible=visible,
                    opacity=self._opacity,
                ))  # fmt: skip
            self.clouds[layer.name] = tuple(handles)
            self.layers[layer.name] = layer
            self.shown[layer.name] = (layer.inner.count + layer.boundary.count, boxes)
            self.problems.pop(layer.name, None)
            if self._gui is not None and layer.name not in self.toggles:
                with self._folder:
                    self._add_toggle(layer.name)
            if layer.name in self.toggles:
                self.toggles[layer.name].value = visible
            self._refresh()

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
