"""Lipschitz bounds of the cell's kinematics for the certified trajectory check: how far
any point of a link, and so any pair's clearance, can move per unit of joint motion
(weights per coordinate of q, per body and per pair; pair groups).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .model import SERIAL_LINKS, TRIPOD_LINKS, CellModel
from .params import N_Q, ConfigError, Scene, SerialParams, TripodParams, TurntableParams
from .tripod import point_speed_bounds


def tripod_tilt_radius(tripod) -> float:
    """Bound [m] on the distance of any tripod link point from the tilt axis (Y0): the
    tilt φ moves such a point by at most this per radian.

    In frame 1 the axis is the line x = −x0, z = 0, so a point's distance from it is
    |(x + x0, z)|. D_i: ≤ R + |x0|. O = (x1, y1, z) with |x1| = r/2 |M11 − M22| ≤ r and
    |y1| = r |M21| ≤ r, so |O − (0, 0, z)| ≤ √2 r; E_i = O + M e_i: ≤ (1 + √2) r;
    O' = O + h n: ≤ √2 r + h. Hence ≤ √(x0² + Z²) + max((1 + √2) r, √2 r + h) with
    Z = max |z| over the z range. Link points are convex combinations of these joint
    points and the distance from a line is convex, so the bound covers them.
    """
    r, h, R = tripod.platform_radius, tripod.tool_offset, tripod.base_radius
    x0 = tripod.base_offset_x
    zmax = max(abs(tripod.z_range[0]), abs(tripod.z_range[1]))
    top = math.hypot(x0, zmax) + max((1 + math.sqrt(2)) * r, math.sqrt(2) * r + h)
    return max(R + abs(x0), top)


def box_tilt_radius(lo, hi, x0: float) -> float:
    """Largest distance [m] of a frame-1 box (lo, hi corners) from the tilt axis: at a
    corner (the distance from a line is convex)."""
    return max(math.hypot(x + x0, z) for x in (lo[0], hi[0]) for z in (lo[2], hi[2]))


def tripod_rates(
    tripod: TripodParams, turntable: TurntableParams
) -> tuple[float, float, float, float, float, float]:
    """(L_z, L_ψ, L_θ, ρ_t, ρ_b, ρ_tt) [m per m or rad]: the tripod links' point-speed
    bounds in frame 1 (:func:`kinematics.tripod.point_speed_bounds`), the tilt radii of the
    tripod links (:func:`tripod_tilt_radius`), of the base edges (R + |x0|) and of the
    turntable box (:func:`box_tilt_radius`)."""
    try:
        lz, lpsi, ltheta = (float(v) for v in point_speed_bounds(tripod))
    except ValueError as exc:  # angle ranges reaching the undefined α of eq. (1)
        raise ConfigError(f"tripod.psi/theta ranges: {exc}") from None
    rho_t = tripod_tilt_radius(tripod)
    rho_b = tripod.base_radius + abs(tripod.base_offset_x)
    rho_tt = box_tilt_radius(*turntable.box_frame1(), tripod.base_offset_x)
    return lz, lpsi, ltheta, rho_t, rho_b, rho_tt


def serial_link_rates(serial: SerialParams) -> np.ndarray:
    """(3, 6) [m per rad or m]: for serial link k (1..3), with S_k = s1 + .. + sk, bounds on
    its points' motion per unit of (θ1, θ2, θ3, x_s, y_s, λ): θ1 turns it about A' (≤ S_k),
    θ2 about B' (≤ S_k − s1), θ3 about C' (link 3 only, ≤ s3), λ about the vertical through
    A' (horizontal distance ≤ S_k); x_s, y_s translate it (1 per m)."""
    s = np.cumsum(serial.link_lengths)
    return np.array([(s[k], s[k] - s[0], serial.link_lengths[2] if k == 2 else 0.0, 1, 1, s[k])
                     for k in range(3)], dtype=np.float64)  # fmt: skip


def body_weights(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Per body (model.body_names order): (w0 (B, 10), w1 (B, 10)) [m per m or rad]:
    bounds on how far any point of the body moves per unit change of each Q field, in
    frame 0 (w0) and, for the tripod side, in frame 1 (w1; frame 0 rows for the rest).

    Tripod links: (L_z, L_ψ, L_θ) plus the tilt radius for φ; the base edges and the
    turntable move only with φ (:func:`tripod_rates`). Serial links:
    :func:`serial_link_rates`. Obstacles do not move.
    """
    tp = scene.tripod
    lz, lpsi, ltheta, rho_t, rho_b, rho_tt = tripod_rates(tp, scene.turntable)
    names = list(TRIPOD_LINKS) + list(SERIAL_LINKS) + ["turntable"]
    names += [f"obstacle:{b.name}" for b in scene.obstacles]
    w0 = np.zeros((len(names), N_Q))
    w1 = np.zeros((len(names), N_Q))
    serial = serial_link_rates(scene.serial)
    for b, name in enumerate(names):
        if name.startswith("base"):
            w0[b, 3] = rho_b
        elif name in TRIPOD_LINKS:
            w1[b, :3] = (lz, lpsi, ltheta)
            w0[b, :4] = (lz, lpsi, ltheta, rho_t)
        elif name == "turntable":
            w0[b, 3] = rho_tt
        elif name in SERIAL_LINKS:
            w0[b, 4:10] = serial[SERIAL_LINKS.index(name)]
            w1[b] = w0[b]
    return w0, w1


def pair_weights(model: CellModel) -> np.ndarray:
    """(P, 10) [m per unit]: bound on how fast each checked pair's clearance changes per
    unit of each Q field. Pairs on the tripod side (links, base, turntable) move rigidly
    with φ, so their relative motion is measured in frame 1; two serial links i < j move
    relative to each other only by the joints between them (θ_m, i < m ≤ j, turning
    link j about joint m: ≤ s_m + .. + s_j); any other pair: the sum of the two bodies'
    frame-0 bounds."""
    w0, w1 = body_weights(model.scene)
    names = model.body_names
    tri = set(TRIPOD_LINKS) | {"turntable"}
    s = model.scene.serial.link_lengths
    out = np.zeros((model.n_pairs, N_Q))
    for p, (a, b) in enumerate(model.pairs):
        na, nb = names[a], names[b]
        if na in tri and nb in tri:
            out[p] = w1[a] + w1[b]
        elif na in SERIAL_LINKS and nb in SERIAL_LINKS:
            i, j = sorted((SERIAL_LINKS.index(na), SERIAL_LINKS.index(nb)))
            for m in range(i + 1, j + 1):
                out[p, 4 + m] = sum(s[m : j + 1])
        else:
            out[p] = w0[a] + w0[b]
    return out


def pair_group_name(na: str, nb: str) -> str:
    """The group a pair is certified in (its weights are the group's maximum)."""
    tri = set(TRIPOD_LINKS) | {"turntable"}
    if na.startswith("obstacle:") or nb.startswith("obstacle:"):
        return "obstacles"
    if na in tri and nb in tri:
        return "tripod"
    if na in SERIAL_LINKS and nb in SERIAL_LINKS:
        return "serial"
    k = na if na in SERIAL_LINKS else nb
    return f"{k}–tripod"


@dataclass(frozen=True, eq=False)
class MotionBounds:
    """Lipschitz weights of a model's pairs, grouped for the certificate.

    Attributes:
        model: the full model (all pairs).
        names: (G,) group names.
        weights: (G, 10) per group: elementwise max of its pairs' weights [m per unit].
        pair_weights: (P, 10) per pair (:func:`pair_weights`).
        pair_group: (P,) group of each pair.
        submodels: per group, the model restricted to its pairs.
        subpairs: per group, the global pair index of each of its pairs.
    """

    model: CellModel
    names: tuple[str, ...]
    weights: np.ndarray
    pair_weights: np.ndarray
    pair_group: np.ndarray
    submodels: tuple[CellModel, ...]
    subpairs: tuple[np.ndarray, ...]

    @property
    def w_all(self) -> np.ndarray:
        """(10,) weights valid for every pair."""
        return self.weights.max(axis=0)


def motion_bounds(model: CellModel) -> MotionBounds:
    """Group the model's pairs (tripod-internal, serial-internal, each serial link against
    the tripod side, obstacles) and their Lipschitz weights."""
    pw = pair_weights(model)
    bn = model.body_names
    keys = [pair_group_name(bn[a], bn[b]) for a, b in model.pairs]
    names = tuple(dict.fromkeys(keys))
    group = np.array([names.index(k) for k in keys], dtype=np.int64)
    weights = np.array([pw[group == g].max(axis=0) for g in range(len(names))])
    subs, idx = [], []
    for g in range(len(names)):
        sel = np.flatnonzero(group == g)
        subs.append(
            dataclasses.replace(
                model,
                pairs=np.ascontiguousarray(model.pairs[sel]),
                pair_kind=np.ascontiguousarray(model.pair_kind[sel]),
                pair_class=np.ascontiguousarray(model.pair_class[sel]),
            )
        )
        idx.append(sel)
    return MotionBounds(model, names, weights, pw, group, tuple(subs), tuple(idx))
