"""matplotlib helpers of the report's pictures (axes in mm): subsampled 3-D scatters and
y = 0 sections of voxel sets."""

from __future__ import annotations

import numpy as np

from kinematics.params import MM


def _subsample(pts: np.ndarray, n: int, seed: int) -> np.ndarray:
    if pts.shape[0] <= n:
        return pts
    rng = np.random.default_rng(seed)
    return pts[rng.choice(pts.shape[0], n, replace=False)]


def _dot(n: int) -> float:
    """Marker size [pt²] for a scatter of n points: big enough to see, small enough to
    show shape."""
    return float(np.clip(6e4 / max(n, 1), 2.0, 25.0))


def _labels3d(ax, frame: str) -> None:
    from matplotlib.ticker import MaxNLocator

    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel(f"x [mm] ({frame})", fontsize=8)
    ax.set_ylabel("y [mm]", fontsize=8)
    ax.set_zlabel("z [mm]", fontsize=8)
    ax.tick_params(labelsize=7)


def _equal3d(ax, pts: np.ndarray) -> None:
    """Equal scale on the three axes around the points."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.maximum(hi - lo, 1.0)
    ax.set_xlim(lo[0], lo[0] + span[0])
    ax.set_ylim(lo[1], lo[1] + span[1])
    ax.set_zlim(lo[2], lo[2] + span[2])
    ax.set_box_aspect(tuple(span))


def _scatter3d(ax, pts: np.ndarray, title: str, frame: str) -> None:
    if pts.shape[0]:
        ax.scatter(*pts.T, s=_dot(len(pts)), c=pts[:, 2], cmap="viridis", alpha=0.6,
                   linewidths=0)  # fmt: skip
        _equal3d(ax, pts)
    ax.set_title(title, fontsize=9)
    _labels3d(ax, frame)


def _section(ax, inner, boundary, title: str, *, y_index: int | None = None,
             labels=("x [mm]", "z [mm]")) -> None:  # fmt: skip
    """The voxels of the plane y = 0 (index j = 0) as an image: certain dark, boundary light."""
    from matplotlib.colors import ListedColormap

    j = 0 if y_index is None else y_index
    sets = [(boundary, 1), (inner, 2)]
    idx = [(v.to_indices(), code) for v, code in sets if v.count]
    idx = [(a[a[:, 1] == j], code) for a, code in idx]
    idx = [(a, code) for a, code in idx if a.shape[0]]
    d = inner.delta / MM
    if not idx:
        ax.set_title(title + " (empty)", fontsize=9)
        return
    allp = np.concatenate([a for a, _ in idx])
    lo = allp.min(axis=0)
    hi = allp.max(axis=0)
    img = np.zeros((hi[2] - lo[2] + 1, hi[0] - lo[0] + 1), dtype=np.int8)
    for a, code in idx:
        img[a[:, 2] - lo[2], a[:, 0] - lo[0]] = code
    ext = ((lo[0] - 0.5) * d, (hi[0] + 0.5) * d, (lo[2] - 0.5) * d, (hi[2] + 0.5) * d)
    cmap = ListedColormap(["white", "#f4a582", "#2166ac"])
    ax.imshow(img, origin="lower", extent=ext, cmap=cmap, vmin=0, vmax=2,
              interpolation="nearest")  # fmt: skip
    ax.set_aspect("equal")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def _section_legend() -> list:
    from matplotlib.patches import Patch

    return [Patch(color="#2166ac", label="certain voxels"),
            Patch(color="#f4a582", label="boundary voxels (possible − certain)")]  # fmt: skip
