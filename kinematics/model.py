"""The cell as capsules and boxes: link table, collision-pair list, packed kernel constants.

Links are spherocylinders (capsules: segment p0p1 + radius) between joint centres:

======  ===========  ===============================================
index   name         segment
======  ===========  ===============================================
0-2     leg1..3      D_i E_i
3-5     platform12.. E_1E_2, E_2E_3, E_3E_1 (platform triangle edges)
6-8     base12..     D_1D_2, D_2D_3, D_3D_1 (base triangle edges)
9       tool         O O' (end-effector axis)
10-12   serial1..3   A'B', B'C', C'G (the serial arm's links)
======  ===========  ===============================================

Bodies that are boxes: the turntable (frame 1) and the scene's obstacles (frame 0).

Pairs: every pair of bodies except (i) *adjacent* ones, which share a joint (a leg and
the two platform / base edges at its ends; consecutive serial links; a leg and the
turntable it is hinged to) — the paper covers those by joint-angle limits (eq. 29), and
(ii) *rigid* ones, whose distance never changes (edges of the same triangle, the tool and
the platform edges, the base edges and the turntable). Everything else is checked, within
each robot and between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import Scene

TRIPOD_LINKS = (
    "leg1", "leg2", "leg3",
    "platform12", "platform23", "platform31",
    "base12", "base23", "base31",
    "tool",
)  # fmt: skip
SERIAL_LINKS = ("serial1", "serial2", "serial3")
LINK_NAMES = TRIPOD_LINKS + SERIAL_LINKS
N_LINKS = len(LINK_NAMES)
TURNTABLE = N_LINKS  # body index of the turntable box

# endpoints into the per-configuration point table: 0-7 tripod (D1 D2 D3 E1 E2 E3 O O'),
# 8-11 serial (A' B' C' G)
LINK_ENDPOINTS = np.array(
    [
        [0, 3], [1, 4], [2, 5],
        [3, 4], [4, 5], [5, 3],
        [0, 1], [1, 2], [2, 0],
        [6, 7],
        [8, 9], [9, 10], [10, 11],
    ],
    dtype=np.int64,
)  # fmt: skip
POINT_LABELS = ("D1", "D2", "D3", "E1", "E2", "E3", "O", "O'", "A'", "B'", "C'", "G")

# rigid groups: bodies whose mutual distances are constant
_PLATFORM_BODY = {"platform12", "platform23", "platform31", "tool"}
_BASE_BODY = {"base12", "base23", "base31", "turntable"}

# packed constant vector layout (float64) for the kernels
G_R, G_r, G_h, G_X0, G_Y0 = 0, 1, 2, 3, 4
G_S1, G_S2, G_S3, G_ZA, G_OFF = 5, 6, 7, 8, 9
G_TT_LO = 10  # 10, 11, 12
G_TT_HI = 13  # 13, 14, 15
G_LSIGN = 16
N_G = 17

KIND_CAPSULE, KIND_TURNTABLE, KIND_OBSTACLE = 0, 1, 2


def _joints(name: str) -> set[str]:
    """Joint labels a body touches (for adjacency)."""
    if name.startswith("leg"):
        i = name[-1]
        return {"D" + i, "E" + i, "turntable-hinge" + i}
    if name.startswith("platform"):
        return {"E" + name[-2], "E" + name[-1]}
    if name.startswith("base"):
        return {"D" + name[-2], "D" + name[-1]}
    if name == "tool":
        return {"O"}
    if name == "turntable":
        return {"turntable-hinge1", "turntable-hinge2", "turntable-hinge3"}
    if name.startswith("serial"):
        k = int(name[-1])
        return {f"S{k - 1}", f"S{k}"}
    return set()  # obstacles touch nothing


def pair_exclusion(a: str, b: str) -> str:
    """'' if the pair (a, b) is checked, else why not ('adjacent' or 'rigid')."""
    if (a in _PLATFORM_BODY and b in _PLATFORM_BODY) or (a in _BASE_BODY and b in _BASE_BODY):
        return "rigid"
    if _joints(a) & _joints(b):
        return "adjacent"
    if a.startswith("obstacle:") and b.startswith("obstacle:"):
        return "static"
    if (
        a.startswith("obstacle:")
        and b == "turntable"
        or b.startswith("obstacle:")
        and a == ("turntable")
    ):
        return "not a link"
    return ""


@dataclass(frozen=True)
class CellModel:
    """Constants of one scene for the interference kernels (pinocchio-style "model").

    Attributes (arrays contiguous):
        body_names: link names, then "turntable", then "obstacle:<name>".
        radii: (n_bodies,) capsule radius [m] (0 for boxes).
        pairs: (P, 2) int64 body indices (a < b, a is always a link).
        pair_kind: (P,) int64, KIND_CAPSULE / KIND_TURNTABLE / KIND_OBSTACLE.
        pair_class: (P,) int64 index into class_rsum for capsule pairs (pairs with the same
            radius sum share a class, so the kernel needs one square root per class).
        class_rsum: (n_classes,) float64 distinct capsule radius sums [m].
        geom: (N_G,) float64 packed geometry (see G_* indices).
        obstacles: (K, 6) float64 boxes lo, hi in frame 0 [m].
        link_length_sq: (N_LINKS,) float64 squared length [m²] of each link whose length
            never changes (platform and base edges √3·r, √3·R, tool h, serial links s_k),
            NaN for the legs; the kernel uses these constants instead of per-configuration
            values.
    """

    scene: Scene
    body_names: tuple[str, ...]
    radii: np.ndarray
    pairs: np.ndarray
    pair_kind: np.ndarray
    pair_class: np.ndarray
    class_rsum: np.ndarray
    geom: np.ndarray
    obstacles: np.ndarray
    link_length_sq: np.ndarray

    @classmethod
    def from_scene(cls, scene: Scene, *, pairs: str = "all") -> CellModel:
        """Build the model; ``pairs`` = 'all' | 'tripod' (tripod-internal only, for coverings)
        | 'tripod-links' (tripod-internal without the turntable, the paper's Section 6 set)
        | 'serial' (serial-internal) | 'between' (serial vs tripod incl. turntable)."""
        tp, ss, tt = scene.tripod, scene.serial, scene.turntable
        names = list(LINK_NAMES) + ["turntable"] + [f"obstacle:{b.name}" for b in scene.obstacles]
        radii = np.zeros(len(names))
        radii[: len(TRIPOD_LINKS)] = tp.link_diameter / 2
        radii[len(TRIPOD_LINKS) : N_LINKS] = ss.link_diameter / 2
        plist: list[tuple[int, int]] = []
        kinds: list[int] = []
        for a in range(N_LINKS):
            for b in range(a + 1, len(names)):
                na, nb = names[a], names[b]
                if pair_exclusion(na, nb):
                    continue
                a_tri, b_tri = na in TRIPOD_LINKS, nb in TRIPOD_LINKS or nb == "turntable"
                a_ser, b_ser = na in SERIAL_LINKS, nb in SERIAL_LINKS
                is_obst = nb.startswith("obstacle:")
                keep = {
                    "all": True,
                    "tripod": a_tri and b_tri,
                    "tripod-links": a_tri and b_tri and nb != "turntable",
                    "serial": a_ser and b_ser,
                    "between": (a_ser and b_tri) or (a_tri and b_ser),
                }.get(pairs)
                if keep is None:
                    raise ValueError(
                        f"pairs must be all|tripod|tripod-links|serial|between, got {pairs!r}"
                    )
                if not keep or (is_obst and pairs != "all"):
                    continue
                plist.append((a, b))
                kinds.append(KIND_OBSTACLE if is_obst else KIND_TURNTABLE if b == TURNTABLE else 0)
        geom = np.zeros(N_G)
        geom[G_R], geom[G_r], geom[G_h] = tp.base_radius, tp.platform_radius, tp.tool_offset
        geom[G_X0], geom[G_Y0] = tp.base_offset_x, tp.base_offset_y
        geom[G_S1 : G_S3 + 1] = ss.link_lengths
        geom[G_ZA], geom[G_OFF], geom[G_LSIGN] = ss.base_height, ss.plane_offset, ss.lambda_sign
        lo, hi = tt.box_frame1()
        geom[G_TT_LO : G_TT_LO + 3] = lo
        geom[G_TT_HI : G_TT_HI + 3] = hi
        obst = np.array([list(b.lo) + list(b.hi) for b in scene.obstacles], dtype=np.float64)
        pairs_arr = np.array(plist, dtype=np.int64).reshape(-1, 2)
        rsum = radii[pairs_arr[:, 0]] + radii[pairs_arr[:, 1]]
        caps = np.array(kinds, dtype=np.int64) == KIND_CAPSULE
        class_rsum = np.unique(rsum[caps]) if caps.any() else np.zeros(1)
        pair_class = np.searchsorted(class_rsum, rsum).clip(0, len(class_rsum) - 1)
        pair_class[~caps] = 0
        link_len = [math.nan] * 3 + [math.sqrt(3) * tp.platform_radius] * 3
        link_len += [math.sqrt(3) * tp.base_radius] * 3 + [tp.tool_offset, *ss.link_lengths]
        return cls(
            scene=scene,
            body_names=tuple(names),
            radii=radii,
            pairs=np.ascontiguousarray(pairs_arr),
            pair_kind=np.array(kinds, dtype=np.int64),
            pair_class=np.ascontiguousarray(pair_class, dtype=np.int64),
            class_rsum=np.ascontiguousarray(class_rsum, dtype=np.float64),
            geom=geom,
            obstacles=np.ascontiguousarray(obst.reshape(-1, 6)),
            link_length_sq=np.square(np.array(link_len, dtype=np.float64)),
        )

    @property
    def n_pairs(self) -> int:
        return int(self.pairs.shape[0])

    def pair_name(self, p: int) -> str:
        a, b = self.pairs[p]
        return f"{self.body_names[a]}–{self.body_names[b]}"

    def pair_names(self) -> list[str]:
        return [self.pair_name(p) for p in range(self.n_pairs)]

    def excluded_pairs(self) -> list[tuple[str, str, str]]:
        """Every pair not checked, with the reason (for docs and tests)."""
        out = []
        for a in range(len(self.body_names)):
            for b in range(a + 1, len(self.body_names)):
                why = pair_exclusion(self.body_names[a], self.body_names[b])
                if why:
                    out.append((self.body_names[a], self.body_names[b], why))
        return out
