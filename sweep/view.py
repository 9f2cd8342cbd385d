"""A sweep's results as a heat map in the viewer (``multirobot view --sweep STORE``).

Two parameters of the sweep form the axes (GUI dropdowns; the others are fixed at a value
picked in a dropdown each); every design point of that slice is a coloured square on the
floor, coloured by the output column picked ("Colour by": volumes, distance, verdict,
shared reach, trajectory outcomes…), with a legend (colour bar with the range and unit, or
one swatch per category). A sweep over the placement's ``x_mm`` and ``y_mm`` is drawn at the
serial platform's positions (like the placement map); any other pair in a 1.2 m panel beside
the cell, labelled with the parameters and their ranges.

Picking a point (a click on its square, or the "Design point" dropdown) moves the cell to it:
the scene of the point is the store's scene text with the point's parameters applied
(:func:`sweep.spec.store_scene`, the function the sweep computed it with). When only the
pose and placement differ from the scene shown, the sliders move (x_s, y_s, λ for a
placement sweep); when the robots' geometry differs (tripod R, leg range, joint limits…)
the scene is rebuilt for the point (viser's scene and GUI reset, a new
:class:`~viewer.cell_view.CellView` on the same server) and the panel redrawn.

This module lives in ``sweep/`` (it reads stores and applies design points) and uses the
viewer below it; ``viewer/`` imports nothing of ``sweep/``.

A missing or damaged store, a sweep with fewer than two varied parameters or without
results raises :class:`SweepViewError` (a ConfigError: exit code 2 on the command line); in
the GUI (:meth:`SweepView.load`) the panel shows it. A point recorded with an error is a grey
square; picking it shows the error and leaves the cell where it is.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from kinematics.params import ConfigError, Scene
from viewer import palette

if TYPE_CHECKING:
    from viewer.cell_view import CellView

log = logging.getLogger(__name__)

PANEL_SIZE = 1.2  # [m] side of the heat-map panel of non-spatial axes
PANEL_GAP = 0.3  # [m] between the cell's placement range and the panel
ANY = "(any)"  # a fixed-parameter dropdown's entry: do not filter on this parameter
NONE_PICKED = "(none)"
VERDICTS = ("intersect", "possible", "safe")  # coverings.placement.VERDICTS, worst first
BOOLS = ("no", "yes")
#: columns that are not outputs to colour by
_NOT_OUTPUTS = ("key", "index", "error", "seconds")
_PLACEMENT_XY = ("placement.x_mm", "placement.y_mm")


class SweepViewError(ConfigError):
    """The store cannot be shown: missing, damaged, not over two parameters, no results."""


def column_unit(name: str) -> str:
    """The unit of a result column, from its name: 'mm', 'm³', 'm²', 'voxels', 'deg', ''."""
    for suffix, unit in (("_mm", "mm"), ("_m3", "m³"), ("_m2", "m²"), ("_voxels", "voxels"),
                         ("_deg", "°"), ("_mm_per_rad", "mm/rad")):  # fmt: skip
        if name.endswith(suffix):
            return unit
    return ""


def _label(key: str) -> str:
    u = column_unit(key)
    return f"{key} [{u}]" if u else key


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "+inf" if v > 0 else ("-inf" if v < 0 else "nan")
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e6):
        return f"{v:.3g}"
    return f"{v:.4g}"


# ------------------------------------------------------------------------------ the data


@dataclass
class SweepData:
    """The results of a store, column by column.

    Attributes:
        path: the store directory; name: the sweep's name; meta: its ``sweep.json``.
        keys: every parameter (scene key), in the sweep file's order.
        axes: the parameters with more than one value (candidates for the heat map's axes).
        params: (n, len(keys)) parameter values of each row [keys' units].
        columns: output column name -> (n,) values (float; str / bool as object arrays).
        kinds: output column name -> 'float' | 'int' | 'str' | 'bool'.
        outputs: the columns a heat map can be coloured by.
        errors: (n,) the error of each row (None when computed).
    """

    path: Path
    name: str
    meta: dict
    keys: tuple[str, ...]
    axes: tuple[str, ...]
    params: np.ndarray
    columns: dict[str, np.ndarray]
    kinds: dict[str, str]
    outputs: tuple[str, ...]
    errors: list[str | None]
    design: str

    @property
    def n(self) -> int:
        return len(self.errors)

    def values(self, key: str) -> np.ndarray:
        """Sorted distinct values of parameter ``key``."""
        return np.unique(self.params[:, self.keys.index(key)])

    def point(self, row: int) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.keys, self.params[row], strict=True)}

    def scene(self, row: int) -> Scene:
        """The validated scene of row ``row`` (ConfigError when its parameters are invalid)."""
        from .spec import store_scene

        return store_scene(self.meta["scene_text"], self.point(row), self.meta["scene_file"])

    def describe(self, row: int) -> str:
        """Markdown: the row's parameters and outputs (or its error)."""
        lines = [", ".join(f"{_label(k)} = {_fmt(v)}" for k, v in self.point(row).items())]
        if self.errors[row]:
            lines.append(f"**Recorded with an error:** {self.errors[row]}")
        else:
            for c in self.outputs:
                v = self.columns[c][row]
                lines.append(f"- {c}: {v if isinstance(v, str | bool) else _fmt(float(v))}")
        return "\n".join(lines)


def load_sweep(path: str | Path) -> SweepData:
    """Read a result store for the heat map; raises :class:`SweepViewError` when it is
    missing or damaged, when fewer than two parameters take more than one value, or when
    it holds no results yet."""
    from .store import StoreError, read_table

    path = Path(path)
    try:
        table = read_table(path)
        meta = _read_meta(path)
    except StoreError as exc:  # (its message names the store)
        raise SweepViewError(f"--sweep: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - a damaged Parquet part: any pyarrow error
        raise SweepViewError(
            f"--sweep {path}: damaged store ({type(exc).__name__}: {exc}); rerun the sweep "
            "into a new store"
        ) from None
    keys = tuple(meta["spec"]["parameters"])
    if table.num_rows == 0:
        raise SweepViewError(
            f"--sweep {path}: no results yet; run `multirobot sweep SPEC --out {path}`"
        )
    try:
        params = np.stack(
            [np.asarray(table.column(k).to_numpy(zero_copy_only=False), float) for k in keys],
            axis=1,
        )
    except KeyError as exc:
        raise SweepViewError(f"--sweep {path}: damaged store (no column {exc})") from None
    axes = tuple(k for j, k in enumerate(keys) if len(np.unique(params[:, j])) > 1)
    if len(axes) < 2:
        raise SweepViewError(
            f"--sweep {path}: a heat map needs a sweep over two parameters; this one varies "
            f"{list(axes) or 'none'} (of {list(keys)})"
        )
    types = dict((n, t) for n, t in meta["columns"])
    columns: dict[str, np.ndarray] = {}
    kinds: dict[str, str] = {}
    for name, kind in types.items():
        if name in keys or name in _NOT_OUTPUTS or name.endswith(".pose"):
            continue
        raw = table.column(name).to_pylist()
        if kind in ("float", "int"):
            columns[name] = np.array([math.nan if v is None else float(v) for v in raw])
        else:
            columns[name] = np.array(raw, dtype=object)
        kinds[name] = kind
    errors = [e or None for e in table.column("error").to_pylist()]
    return SweepData(
        path=path,
        name=str(meta.get("name", path.name)),
        meta=meta,
        keys=keys,
        axes=axes,
        params=params,
        columns=columns,
        kinds=kinds,
        outputs=tuple(columns),
        errors=errors,
        design=str(meta["spec"].get("design", {}).get("kind", "grid")),
    )


def _read_meta(path: Path) -> dict:
    from .store import StoreError, read_meta

    meta = read_meta(path)
    for k in ("spec", "columns", "scene_text", "scene_file"):
        if k not in meta:
            raise StoreError(f"{path / 'sweep.json'}: damaged (no {k!r})")
    return meta


# ------------------------------------------------------------------------------ the grid


@dataclass
class Legend:
    """What the colours mean: a colour bar (lo, hi, unit) or categories [(label, rgb)]."""

    title: str
    unit: str = ""
    lo: float = math.nan
    hi: float = math.nan
    categories: tuple[tuple[str, tuple[int, int, int]], ...] = ()
    extra: tuple[tuple[str, tuple[int, int, int]], ...] = ()  # error, beyond the margin

    def html(self) -> str:
        def sw(rgb, label):
            return (
                f"<span style='display:inline-block;width:0.9em;height:0.9em;"
                f"background:{palette.css(rgb)};vertical-align:middle;"
                f"border:1px solid #888'></span> {label}"
            )

        unit = f" [{self.unit}]" if self.unit else ""
        parts = [f"<div style='font-size:0.8em'><b>{self.title}</b>{unit}<br>"]
        if self.categories:
            parts.append(" &nbsp; ".join(sw(c, lab) for lab, c in self.categories))
        else:
            parts.append(
                f"<div style='height:0.9em;background:{palette.css_gradient()};"
                "border:1px solid #888'></div>"
                f"<div style='display:flex;justify-content:space-between'><span>"
                f"{_fmt(self.lo)}</span><span>{_fmt(self.hi)}</span></div>"
            )
        if self.extra:
            parts.append("<br>" + " &nbsp; ".join(sw(c, lab) for lab, c in self.extra))
        parts.append("</div>")
        return "".join(parts)


@dataclass
class HeatGrid:
    """One slice of the sweep: the rows shown, where and in which colour.

    Attributes:
        x_key, y_key: the axes' parameters; column: the output coloured by.
        rows: (m,) row indices of the cells; x, y: (m,) their parameter values.
        value: (m,) the coloured value (category code for str / bool columns; NaN: error).
        colors: (m, 3) uint8.
        legend: the :class:`Legend`.
        xs, ys: sorted distinct axis values of the slice.
        overlaps: cells holding more than one row (only with a fixed parameter "(any)").
    """

    x_key: str
    y_key: str
    column: str
    rows: np.ndarray
    x: np.ndarray
    y: np.ndarray
    value: np.ndarray
    colors: np.ndarray
    legend: Legend
    xs: np.ndarray
    ys: np.ndarray
    overlaps: int


def heat_grid(
    data: SweepData, x_key: str, y_key: str, column: str, fixed: dict[str, float | None]
) -> HeatGrid:
    """The slice of ``data`` with ``x_key`` / ``y_key`` as axes and every other parameter at
    ``fixed[key]`` (None or missing: any value), coloured by ``column``."""
    for k in (x_key, y_key):
        if k not in data.keys:
            raise SweepViewError(f"axis {k!r}: not a parameter of the sweep {list(data.keys)}")
    if x_key == y_key:
        raise SweepViewError(f"axes: x and y are both {x_key!r}; pick two parameters")
    if column not in data.columns:
        raise SweepViewError(f"colour by {column!r}: not an output; known: {list(data.outputs)}")
    mask = np.ones(data.n, bool)
    for j, k in enumerate(data.keys):
        v = fixed.get(k)
        if k not in (x_key, y_key) and v is not None:
            mask &= data.params[:, j] == v
    rows = np.flatnonzero(mask)
    jx, jy = data.keys.index(x_key), data.keys.index(y_key)
    x, y = data.params[rows, jx], data.params[rows, jy]
    # one row per cell (the first by index); with "(any)" several rows may share one
    _, first = np.unique(np.stack([x, y], 1), axis=0, return_index=True)
    overlaps = len(rows) - len(first)
    keep = np.sort(first)
    rows, x, y = rows[keep], x[keep], y[keep]
    err = np.array([data.errors[r] is not None for r in rows], bool)
    raw = data.columns[column][rows]
    kind = data.kinds[column]
    colors = np.empty((len(rows), 3), np.uint8)
    title = column
    if kind in ("str", "bool"):
        from viewer.placement_view import COLORS

        if kind == "bool":
            cats = [(lab, c) for lab, c in zip(BOOLS, ((120, 120, 200), (255, 191, 0)),
                                               strict=True)]  # fmt: skip
            names = list(BOOLS)
            code = [names[int(bool(v))] if v is not None else None for v in raw]
        else:
            known = sorted(
                {str(v) for v in raw if v is not None},
                key=lambda s: (VERDICTS.index(s) if s in VERDICTS else 99, s),
            )
            names = known
            vcol = {v: _rgb(COLORS[i]) for i, v in enumerate(VERDICTS)}
            extra_cols = palette.colormap(np.linspace(0, 1, max(len(known), 2)))
            cats = [(s, vcol.get(s, _rgb(extra_cols[i]))) for i, s in enumerate(known)]
            code = [str(v) if v is not None else None for v in raw]
        value = np.array([names.index(c) if c is not None else math.nan for c in code], float)
        cmap = dict(cats)
        for i, c in enumerate(code):
            colors[i] = cmap[c] if c is not None else palette.HEAT_ERROR
        legend = Legend(title, categories=tuple(cats))
    else:
        value = np.asarray(raw, float)
        fin = np.isfinite(value) & ~err
        lo = float(value[fin].min()) if fin.any() else math.nan
        hi = float(value[fin].max()) if fin.any() else math.nan
        t = (value - lo) / (hi - lo) if hi > lo else np.full(len(value), 0.5)
        colors[:] = palette.colormap(np.where(fin, t, 0.0))
        beyond = (value == math.inf) & ~err
        colors[beyond] = palette.HEAT_BEYOND
        legend = Legend(title, column_unit(column), lo, hi)
        if beyond.any():
            legend.extra += (("+inf: beyond the checker's index margin (safe)",
                              palette.HEAT_BEYOND),)  # fmt: skip
    colors[err] = palette.HEAT_ERROR
    value[err] = math.nan
    if err.any():
        legend.extra += (("recorded with an error", palette.HEAT_ERROR),)
    return HeatGrid(x_key, y_key, column, rows, x, y, value, colors, legend,
                    np.unique(x), np.unique(y), overlaps)  # fmt: skip


# ------------------------------------------------------------------------------ layout


@dataclass(frozen=True)
class Layout:
    """Where a slice is drawn on the floor: cell centres (m, 2) [m, frame 0], half sizes."""

    centres: np.ndarray
    half: tuple[float, float]
    spatial: bool  # True: the placement's x_s, y_s; False: an abstract panel
    box: tuple[float, float, float, float]  # x0, y0, x1, y1 of the whole map [m]

    def cell_at(self, p) -> int | None:
        """Index of the cell containing floor point ``p`` (x, y) [m], or None."""
        if len(self.centres) == 0:
            return None
        d = np.abs(self.centres - np.asarray(p, float)[:2])
        inside = (d[:, 0] <= self.half[0] * 1.0001) & (d[:, 1] <= self.half[1] * 1.0001)
        hit = np.flatnonzero(inside)
        return int(hit[0]) if len(hit) else None


def layout(grid: HeatGrid, scene: Scene, design: str) -> Layout:
    """Cells at the placement (x_mm, y_mm axes), else in a panel beside the cell: a grid
    design by value index (equal cells), a sampled one linearly in the values."""
    if (grid.x_key, grid.y_key) == _PLACEMENT_XY:
        cx, cy = grid.x * 1e-3, grid.y * 1e-3

        def spacing(v):
            d = np.diff(np.unique(v))
            return float(d.min()) if len(d) else 0.05

        hx, hy = 0.45 * spacing(cx), 0.45 * spacing(cy)
        centres = np.stack([cx, cy], 1)
        return Layout(centres, (hx, hy), True,
                      (cx.min() - hx, cy.min() - hy, cx.max() + hx, cy.max() + hy))  # fmt: skip
    y1 = min(scene.placement_ranges.y_range[0], -0.5) - PANEL_GAP
    x0, y0 = -0.5 * PANEL_SIZE, y1 - PANEL_SIZE
    if design == "grid":
        ix = np.searchsorted(grid.xs, grid.x)
        iy = np.searchsorted(grid.ys, grid.y)
        w, h = PANEL_SIZE / len(grid.xs), PANEL_SIZE / len(grid.ys)
        centres = np.stack([x0 + (ix + 0.5) * w, y0 + (iy + 0.5) * h], 1)
        return Layout(centres, (0.45 * w, 0.45 * h), False, (x0, y0, x0 + PANEL_SIZE, y1))
    side = 0.9 * PANEL_SIZE / math.sqrt(max(len(grid.x), 1))

    def lin(v, vals, a):
        lo, hi = float(vals.min()), float(vals.max())
        f = (v - lo) / (hi - lo) if hi > lo else np.full(len(v), 0.5)
        return a + 0.5 * side + f * (PANEL_SIZE - side)

    centres = np.stack([lin(grid.x, grid.xs, x0), lin(grid.y, grid.ys, y0)], 1)
    return Layout(centres, (0.45 * side, 0.45 * side), False, (x0, y0, x0 + PANEL_SIZE, y1))


def raster(lay: Layout, colors: np.ndarray, px_per_m: float = 400.0) -> np.ndarray:
    """The heat map as an (h, w, 3) uint8 image of ``lay.box``: row 0 at y0 (viser draws
    an image's row 0 at its local -y), column 0 at x0; cells in ``colors`` (m, 3), the
    rest :data:`palette.HEAT_BOARD`. At least 4 pixels per cell, at most 2048 per side."""
    x0, y0, x1, y1 = lay.box
    hx, hy = lay.half
    res = max(px_per_m, 4.0 / max(min(hx, hy), 1e-6))
    res = min(res, 2048.0 / max(x1 - x0, y1 - y0))
    w, h = max(int(round((x1 - x0) * res)), 1), max(int(round((y1 - y0) * res)), 1)
    img = np.empty((h, w, 3), np.uint8)
    img[:] = palette.HEAT_BOARD
    for (cx, cy), c in zip(lay.centres, colors, strict=True):
        c0, c1 = (int(round((v - x0) * res)) for v in (cx - hx, cx + hx))
        r0, r1 = (int(round((v - y0) * res)) for v in (cy - hy, cy + hy))
        img[max(r0, 0) : max(r1, r0 + 1), max(c0, 0) : max(c1, c0 + 1)] = c
    return img


# ------------------------------------------------------------------------------ the view


class SweepView:
    """The heat map of a sweep store in a :class:`CellView` (its "Sweep" GUI folder).

    Attributes:
        view: the cell view shown (replaced when a picked point changes the geometry).
        data: the loaded :class:`SweepData` (None when the store could not be read).
        grid, layout_: the slice drawn; picked: the row the cell shows (or None).
        x_axis, y_axis, color_by, fixed (key -> dropdown), points, toggle: GUI handles.
        status, info, legend: GUI text.
    """

    def __init__(self, view: CellView, store: str | Path | SweepData | None = None) -> None:
        self.view = view
        self.data: SweepData | None = None
        self.error = ""
        self.grid: HeatGrid | None = None
        self.layout_: Layout | None = None
        self.picked: int | None = None
        self.rebuilds = 0  # scenes built for picked points
        self._lock = threading.RLock()
        self._quiet = False
        self._x: str | None = None
        self._y: str | None = None
        self._color: str | None = None
        self._fixed: dict[str, float | None] = {}
        self.folder: Any = None
        self.cells: Any = None
        self.marker: Any = None
        self.labels: list = []
        self._out_dir, self._layers_dir = view.out_dir, view.layers.directory
        self._build_panel()
        if store is not None:
            self.load(store)

    # ------------------------------------------------------------------ API

    def load(self, store: str | Path | SweepData) -> bool:
        """Show a store (or loaded data); a store that cannot be shown leaves the panel
        saying why (returns False), the viewer keeps running."""
        try:
            data = store if isinstance(store, SweepData) else load_sweep(store)
        except SweepViewError as exc:
            log.warning("%s", exc)
            self.error = str(exc)
            self.data = None
            self._build_panel()
            return False
        with self._lock:
            self.data, self.error, self.picked = data, "", None
            self._x, self._y = data.axes[0], data.axes[1]
            self._color = _default_column(data)
            self._fixed = {k: _first_fixed(data, k) for k in data.axes[2:]}
            self._build_panel()
        return True

    def set_axes(self, x_key: str, y_key: str) -> None:
        with self._lock:
            self._x, self._y = x_key, y_key
            for k in self._x, self._y:
                self._fixed.pop(k, None)
            assert self.data is not None
            for k in self.data.axes:
                if k not in (x_key, y_key) and k not in self._fixed:
                    self._fixed[k] = _first_fixed(self.data, k)
            self._build_panel()

    def set_column(self, column: str) -> None:
        with self._lock:
            self._color = column
            self._redraw()

    def set_fixed(self, key: str, value: float | None) -> None:
        """Fix parameter ``key`` at ``value`` [key's unit] (None: any value)."""
        with self._lock:
            self._fixed[key] = value
            self._redraw()

    def pick(self, row: int) -> bool:
        """Move the cell to design point ``row`` of the store: the sliders when only the
        pose / placement differ from the scene shown, else a scene rebuilt for the point.
        A point recorded with an error (or whose scene is invalid) is not shown: the panel
        says why; returns whether the cell moved."""
        with self._lock:
            data = self.data
            assert data is not None
            self.picked = row
            if data.errors[row]:
                self._say(f"Design point {row}: {data.describe(row)}\n\nThe cell is not moved.")
                self._mark()
                return False
            try:
                scene = data.scene(row)
            except ConfigError as exc:
                self._say(f"Design point {row}: its scene is invalid: {exc}")
                return False
            try:
                if _same_geometry(scene, self.view.scene):
                    self.view.set_pose(scene.pose, range_check=False)
                else:
                    self._rebuild(scene)
            except ConfigError as exc:
                self._say(f"Design point {row}: {exc}")
                return False
            self._say(f"**Design point {row}** (shown):\n\n{data.describe(row)}")
            self._mark()
            return True

    def pick_at(self, ray_origin, ray_direction) -> int | None:
        """Pick the cell a pointer ray hits (what a click on the heat map calls); returns
        the row or None."""
        if self.layout_ is None or self.grid is None:
            return None
        o, d = np.asarray(ray_origin, float), np.asarray(ray_direction, float)
        z = self._z()
        if abs(d[2]) < 1e-12:
            return None
        t = (z - o[2]) / d[2]
        if t < 0:
            return None
        cell = self.layout_.cell_at(o + t * d)
        if cell is None:
            return None
        row = int(self.grid.rows[cell])
        self.pick(row)
        return row

    # ------------------------------------------------------------------ building

    def _z(self) -> float:
        return self.view.floor_z + 0.003

    def _rebuild(self, scene: Scene) -> None:
        """A new CellView for ``scene`` on the same server (scene graph and GUI reset)."""
        from viewer.cell_view import CellView

        server = self.view.server
        with server.atomic():
            server.scene.reset()
            server.gui.reset()
        self.folder = self.cells = self.marker = None
        self.labels = []
        old = self.view

        def build(sc: Scene) -> CellView:
            return CellView(sc, server=server, background_layers=False, out_dir=self._out_dir,
                            layers_dir=self._layers_dir, range_check=old.range_check)  # fmt: skip

        try:
            self.view = build(scene)
        except Exception as exc:  # noqa: BLE001 - shown in the panel; the old scene is back
            log.exception("building the scene of a design point failed")
            with server.atomic():
                server.scene.reset()
                server.gui.reset()
            self.view = build(old.scene)
            self._build_panel()
            raise SweepViewError(f"the scene of this point cannot be drawn: {exc}") from exc
        self.rebuilds += 1
        self._build_panel()

    def _build_panel(self) -> None:
        """The "Sweep" folder (and the heat map) from the current state."""
        gui = self.view.server.gui
        if self.folder is not None:
            self.folder.remove()
        self._quiet = True
        try:
            self.folder = gui.add_folder("Sweep")
            with self.folder:
                self.info = gui.add_markdown(self._info_text())
                self.status = gui.add_markdown("")
                self.toggle = self.x_axis = self.y_axis = self.color_by = self.points = None
                self.fixed: dict[str, Any] = {}
                self.legend = None
                if self.data is None:
                    return
                data = self.data
                self.color_by = gui.add_dropdown(
                    "Colour by", data.outputs, initial_value=self._color
                )
                self.x_axis = gui.add_dropdown("x axis", data.axes, initial_value=self._x)
                self.y_axis = gui.add_dropdown("y axis", data.axes, initial_value=self._y)
                for k in data.axes:
                    if k in (self._x, self._y):
                        continue
                    opts = (*(_fmt(v) for v in data.values(k)), ANY)
                    v = self._fixed.get(k)
                    self.fixed[k] = dd = gui.add_dropdown(
                        f"{_label(k)} at", opts, initial_value=ANY if v is None else _fmt(v)
                    )
                    dd.on_update(self._fixed_callback(k))
                self.toggle = gui.add_checkbox("Show heat map", initial_value=True)
                self.legend = gui.add_html("")
                self.points = gui.add_dropdown("Design point", (NONE_PICKED,))
        finally:
            self._quiet = False
        self.color_by.on_update(self._column_callback)
        self.x_axis.on_update(self._axis_callback)
        self.y_axis.on_update(self._axis_callback)
        self.toggle.on_update(lambda _: self._visibility())
        self.points.on_update(self._point_callback)
        self._redraw()

    def _info_text(self) -> str:
        if self.data is None:
            return f"**Sweep unavailable:** {self.error}" if self.error else "No sweep loaded."
        d = self.data
        n_err = sum(e is not None for e in d.errors)
        const = [k for k in d.keys if k not in d.axes]
        fixed = (
            ", constant: " + ", ".join(f"{_label(k)} = {_fmt(d.values(k)[0])}" for k in const)
            if const
            else ""
        )
        return (
            f"Sweep **{d.name}** ({d.path}): {d.n} points ({n_err} with an error), "
            f"{d.design} design over {', '.join(_label(k) for k in d.axes)}{fixed}. "
            "Click a square (or pick it below) to move the cell there."
        )

    def _say(self, text: str) -> None:
        if self.status is not None:
            self.status.content = text

    def _column_callback(self, event) -> None:
        if not self._quiet:
            self.set_column(str(event.target.value))

    def _fixed_callback(self, key: str):
        def cb(event) -> None:
            if self._quiet:
                return
            v = str(event.target.value)
            self.set_fixed(key, None if v == ANY else _value_of(self.data, key, v))

        return cb

    def _axis_callback(self, _event) -> None:
        if self._quiet or self.x_axis is None or self.y_axis is None:
            return
        x, y = str(self.x_axis.value), str(self.y_axis.value)
        if x == y:  # swapped into one another: keep the other axis distinct
            other = self._x if x != self._x else self._y
            assert other is not None
            y = other
        # the new panel is built from a callback of the old one: do it on another thread
        threading.Thread(target=self.set_axes, args=(x, y), daemon=True).start()

    def _point_callback(self, event) -> None:
        if self._quiet or self.grid is None:
            return
        label = str(event.target.value)
        if label == NONE_PICKED:
            return
        row = int(label.split(":", 1)[0].split("#")[1])
        threading.Thread(target=self.pick, args=(row,), daemon=True).start()

    def _redraw(self) -> None:
        """Draw the slice of the current axes / fixed values / column."""
        data = self.data
        if data is None or self._x is None or self._y is None or self._color is None:
            return
        sc = self.view.server.scene
        try:
            grid = heat_grid(data, self._x, self._y, self._color, self._fixed)
        except SweepViewError as exc:
            self._say(str(exc))
            return
        lay = layout(grid, self.view.scene, data.design)
        self.grid, self.layout_ = grid, lay
        z = self._z()
        # the cells: one image (unlit: its colours are shown exactly, whatever the lights)
        # on a plane over the map's box; a click on it is a pick
        img = raster(lay, grid.colors)
        x0, y0, x1, y1 = lay.box
        self.cells = sc.add_image(
            "/sweep/cells", img, render_width=x1 - x0, render_height=y1 - y0, format="png",
            position=(0.5 * (x0 + x1), 0.5 * (y0 + y1), z), cast_shadow=False,
            receive_shadow=False,
        )  # fmt: skip
        self.cells.on_click(lambda e: self.pick_at(e.ray_origin, e.ray_direction))
        self._labels(grid, lay, z)
        assert self.legend is not None and self.points is not None
        self.legend.content = grid.legend.html()
        opts = [NONE_PICKED] + [self._point_label(int(r), i) for i, r in enumerate(grid.rows)]
        self._quiet = True
        try:
            self.points.options = tuple(opts)
            self.points.value = NONE_PICKED  # type: ignore[misc]  # viser setter typing
        finally:
            self._quiet = False
        note = f"{len(grid.rows)} points in this slice"
        if grid.overlaps:
            note += f" ({grid.overlaps} hidden under others: fix the other parameters)"
        self._say(note + ".")
        self._mark()
        self._visibility()

    def _point_label(self, row: int, i: int) -> str:
        assert self.grid is not None and self.data is not None
        g = self.grid
        v = self.data.columns[g.column][row]
        if self.data.errors[row]:
            shown = "error"
        elif isinstance(v, str | bool) or v is None:
            shown = str(v)
        else:
            shown = f"{_fmt(float(v))} {column_unit(g.column)}".strip()
        return f"#{row}: {_fmt(g.x[i])}, {_fmt(g.y[i])} → {shown}"

    def _labels(self, grid: HeatGrid, lay: Layout, z: float) -> None:
        sc = self.view.server.scene
        x0, y0, x1, y1 = lay.box
        name = self.data.name if self.data else ""
        x_text = f"{_label(grid.x_key)}: {_fmt(grid.xs.min())} … {_fmt(grid.xs.max())} →"
        y_text = f"{_label(grid.y_key)}: {_fmt(grid.ys.min())} … {_fmt(grid.ys.max())} ↑"
        self.labels = [
            sc.add_label("/sweep/labels/x", x_text, position=(0.5 * (x0 + x1), y0 - 0.06, z),
                         anchor="top-center"),
            sc.add_label("/sweep/labels/y", y_text, position=(x0 - 0.06, 0.5 * (y0 + y1), z),
                         anchor="center-right"),
            sc.add_label("/sweep/labels/title", f"{name}: {_label(grid.column)}",
                         position=(0.5 * (x0 + x1), y1 + 0.06, z), anchor="bottom-center"),
        ]  # fmt: skip

    def _mark(self) -> None:
        """Outline the picked point's cell (hidden when it is not in the slice)."""
        sc = self.view.server.scene
        g, lay = self.grid, self.layout_
        cell = None
        if g is not None and lay is not None and self.picked is not None:
            hit = np.flatnonzero(g.rows == self.picked)
            cell = int(hit[0]) if len(hit) else None
        if cell is None or lay is None:
            if self.marker is not None:
                self.marker.visible = False
            return
        cx, cy = lay.centres[cell]
        hx, hy = (1.08 * h for h in lay.half)
        c = np.array([[cx - hx, cy - hy], [cx + hx, cy - hy], [cx + hx, cy + hy],
                      [cx - hx, cy + hy]])  # fmt: skip
        z = self._z() + 0.002
        seg = np.array([[[*c[i], z], [*c[(i + 1) % 4], z]] for i in range(4)], np.float32)
        self.marker = sc.add_line_segments(
            "/sweep/picked", seg, palette.HEAT_PICKED, thickness=3.0, thickness_units="screen"
        )
        self.marker.visible = bool(self.toggle.value) if self.toggle is not None else True

    def _visibility(self) -> None:
        on = bool(self.toggle.value) if self.toggle is not None else False
        for h in (self.cells, *self.labels):
            if h is not None:
                h.visible = on
        if self.marker is not None and not on:
            self.marker.visible = False


def _rgb(c) -> tuple[int, int, int]:
    return (int(c[0]), int(c[1]), int(c[2]))


def _value_of(data: SweepData | None, key: str, text: str) -> float:
    assert data is not None
    for v in data.values(key):
        if _fmt(v) == text:
            return float(v)
    raise SweepViewError(f"{key}: no value {text!r} in the sweep")


def _first_fixed(data: SweepData, key: str) -> float | None:
    """A parameter's value when it leaves the axes: a grid's first value; in a sampled
    design (random, Sobol) every point has its own values, so "(any)" (None)."""
    return float(data.values(key)[0]) if data.design == "grid" else None


def _default_column(data: SweepData) -> str:
    """A useful first colouring: a placement distance, else shared reach, else the first."""
    for prefix in ("placement.", "shared_reach.certain_m3", "tripod_workspace.certain"):
        for c in data.outputs:
            if c.startswith(prefix) and c.endswith(("_mm", "_m3")):
                return c
    return data.outputs[0]


#: the Scene fields that make the cell's geometry (the rest: name, current and named poses)
GEOMETRY = ("tripod", "turntable", "serial", "placement_ranges", "obstacles", "covering")


def _same_geometry(a: Scene, b: Scene) -> bool:
    """Whether ``a`` and ``b`` have the same robots, turntable, obstacles, ranges and
    covering settings (they may differ in the current pose and placement, which the sliders
    show, and in the named poses, which inherit the scene's placement)."""
    try:
        return all(bool(getattr(a, f) == getattr(b, f)) for f in GEOMETRY)
    except (ValueError, TypeError):  # array fields that do not compare: rebuild
        return False


# ------------------------------------------------------------------------------ command line


def add_sweep_argument(p) -> None:
    """``view --sweep STORE`` (argparse parser ``p``)."""
    p.add_argument(
        "--sweep",
        default=None,
        metavar="STORE",
        help="show a sweep's result store (multirobot sweep --out STORE) as a heat map; "
        "the cell is the store's scene",
    )


def once_text(sv: SweepView) -> str:
    """What ``view --sweep STORE --once`` prints: the store, the slice, the legend's range."""
    d, g = sv.data, sv.grid
    assert d is not None and g is not None
    n_err = sum(e is not None for e in d.errors)
    lines = [
        f"sweep {d.name} ({d.path}): {d.n} points, {n_err} with an error; axes "
        f"{_label(g.x_key)} x {_label(g.y_key)}, coloured by {_label(g.column)}",
        f"slice: {len(g.rows)} points"
        + "".join(f", {_label(k)} = {ANY if v is None else _fmt(v)}" for k, v in sv._fixed.items()),
    ]
    lg = g.legend
    if lg.categories:
        lines.append("colours: " + ", ".join(lab for lab, _ in lg.categories))
    else:
        lines.append(f"colour scale: {_fmt(lg.lo)} … {_fmt(lg.hi)} {lg.unit}".rstrip())
    return "\n".join(lines)


def run_from_args(args, port: int) -> int:
    """``multirobot view --sweep STORE``: the store's scene with the heat map panel.

    A store that cannot be shown raises :class:`SweepViewError` (exit code 2) before the
    viewer starts."""
    from viewer.cell_view import CellView

    from .spec import store_scene

    data = load_sweep(args.sweep)
    if getattr(args, "scene", None):
        raise SweepViewError(
            f"--sweep {args.sweep}: the store holds the scene its points were computed on; "
            f"give no scene file (got {args.scene})"
        )
    if getattr(args, "pose", None):
        raise SweepViewError("--sweep: --pose is not used (pick a design point in the GUI)")
    scene = store_scene(data.meta["scene_text"], {}, data.meta["scene_file"])
    view = CellView(
        scene,
        host=args.host,
        port=port,
        layers_dir=args.layers,
        background_layers=False,
        range_check=getattr(args, "range_check", True),
    )
    serve = False
    try:
        sv = SweepView(view, data)
        if args.once:
            print(f"multirobot view: scene {scene.name}, {view.url}")  # noqa: T201
            print(once_text(sv))  # noqa: T201
        else:
            print(f"multirobot view: open {view.url}  (Ctrl-C to stop)")  # noqa: T201
            serve = True
    finally:
        if not serve:
            view.close()
    if serve:
        view.serve()
    return 0
