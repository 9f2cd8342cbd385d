"""Robot, scene and configuration parameters: frozen dataclasses validated at construction.

Everything here is SI (metres, radians). Degrees and millimetres exist only in the scene
files (keys say their unit, see :mod:`kinematics.config`) and in GUI labels. Every invalid
value raises :class:`ConfigError` naming the field, its unit and the allowed range.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields

import numpy as np

#: Column order of a configuration vector q (N, 10), SI units.
Q_FIELDS = ("z", "psi", "theta", "phi", "theta1", "theta2", "theta3", "x_s", "y_s", "lam")
#: Unit of each column at the edges (scene files, CLI, GUI), and the factor SI -> edge unit.
Q_UNITS = ("mm", "deg", "deg", "deg", "deg", "deg", "deg", "mm", "mm", "deg")
N_Q = len(Q_FIELDS)

MM = 1e-3
DEG = math.pi / 180.0

_TURNS = 10 * 2 * math.pi  # ±3600°: the kernels' sin/cos keep 1 ulp to |x| ≤ 100 rad
#: Where a configuration is computed at all, whatever the scene (SI): lengths ±10 m
#: (x_s, y_s ±100 m, the widest placement range a scene may set), angles ±10 turns. A
#: scene's own ranges (:meth:`Scene.pose_ranges`) are checked at the edges on top.
Q_DOMAIN = {
    f: (
        (-100.0, 100.0) if f in ("x_s", "y_s") else (-10.0, 10.0) if f == "z" else (-_TURNS, _TURNS)
    )
    for f in Q_FIELDS
}


def to_edge_units(field_name: str, value: float) -> float:
    """SI value of configuration field -> the unit people think in (mm or deg)."""
    unit = Q_UNITS[Q_FIELDS.index(field_name)]
    return value / MM if unit == "mm" else value / DEG


def from_edge_units(field_name: str, value: float) -> float:
    """Edge-unit (mm or deg) value of a configuration field -> SI."""
    unit = Q_UNITS[Q_FIELDS.index(field_name)]
    return value * MM if unit == "mm" else value * DEG


#: Slack of the pose range checks (SI: m or rad): values written in mm / deg round-trip.
RANGE_TOL = 1e-9


class ConfigError(ValueError):
    """Invalid parameter: the message names the field, its unit and the allowed range."""


def _fmt(value: float, unit: str) -> str:
    if unit == "mm":
        return f"{value / MM:g} mm"
    if unit == "deg":
        return f"{value / DEG:g} deg"
    return f"{value:g}"


def _check_finite(name: str, value: float, unit: str) -> None:
    if not isinstance(value, int | float) or isinstance(value, bool):
        raise ConfigError(f"{name}: expected a number in {unit}, got {value!r}")
    if not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r} {unit}: must be a finite number")


def _check_positive(name: str, value: float, unit: str = "mm") -> None:
    _check_finite(name, value, unit)
    if value <= 0:
        raise ConfigError(f"{name} = {_fmt(value, unit)}: must be > 0 {unit}")


def _check_range(name: str, lo: float, hi: float, unit: str, bound: tuple[float, float]) -> None:
    """lo < hi, both inside the closed bound."""
    _check_finite(name + " (min)", lo, unit)
    _check_finite(name + " (max)", hi, unit)
    if not lo < hi:
        raise ConfigError(
            f"{name}: range [{_fmt(lo, unit)}, {_fmt(hi, unit)}] is empty or reversed; "
            "min must be < max"
        )
    b_lo, b_hi = bound
    tol = 1e-12
    if lo < b_lo - tol or hi > b_hi + tol:
        raise ConfigError(
            f"{name}: range [{_fmt(lo, unit)}, {_fmt(hi, unit)}] must lie within "
            f"[{_fmt(b_lo, unit)}, {_fmt(b_hi, unit)}]"
        )


@dataclass(frozen=True)
class TripodParams:
    """The parallel tripod on its tilting base (paper Section 3, Fig. 2).

    Frame 1 is the tripod's base frame: D_i on a circle of radius R in its z = 0 plane
    at 0°, 120°, 240°; frame 0 is the cell frame: frame 1 shifted by (x0, 0, 0), turned
    by φ about Y0 (eq. 18), shifted by (0, y0, 0).
    """

    base_radius: float = 400 * MM  # R [m]
    platform_radius: float = 100 * MM  # r [m]
    tool_offset: float = 100 * MM  # h [m], O -> O' along the platform normal
    leg_min: float = 300 * MM  # l_min [m]
    leg_max: float = 600 * MM  # l_max [m]
    # The paper gives no link diameter; 30 mm is a plausible tube for 300-600 mm legs and
    # is the value for which the paper's Section 8 outcomes all hold (see README notes).
    link_diameter: float = 30 * MM
    base_offset_x: float = 0.0  # x0 [m] (eq. 18); the paper never gives a value
    base_offset_y: float = 0.0  # y0 [m]
    # Limits of the joint angles beta at E_i (eqs 29-32); not given by the paper.
    joint_angle_min: float = 10 * DEG
    joint_angle_max: float = 170 * DEG
    det_sign: int = -1  # required sign of det J (eq. 27); the paper keeps the negative one
    z_range: tuple[float, float] = (0.0, 700 * MM)  # initial covering box / slider range
    psi_range: tuple[float, float] = (-90 * DEG, 90 * DEG)
    theta_range: tuple[float, float] = (-90 * DEG, 90 * DEG)
    phi_range: tuple[float, float] = (0.0, 90 * DEG)

    def __post_init__(self) -> None:
        for name in ("base_radius", "platform_radius", "tool_offset", "link_diameter"):
            _check_positive(f"tripod.{name}_mm", getattr(self, name))
        _check_positive("tripod.leg_min_mm", self.leg_min)
        _check_positive("tripod.leg_max_mm", self.leg_max)
        if not self.leg_min < self.leg_max:
            raise ConfigError(
                f"tripod.leg_min_mm = {_fmt(self.leg_min, 'mm')} must be < tripod.leg_max_mm"
                f" = {_fmt(self.leg_max, 'mm')}"
            )
        _check_finite("tripod.base_offset_x_mm", self.base_offset_x, "mm")
        _check_finite("tripod.base_offset_y_mm", self.base_offset_y, "mm")
        _check_range(
            "tripod.joint_angle_[min|max]_deg",
            self.joint_angle_min,
            self.joint_angle_max,
            "deg",
            (0.0, math.pi),
        )
        if self.det_sign not in (-1, 1):
            raise ConfigError(f"tripod.det_j_sign = {self.det_sign!r}: must be -1 or +1")
        _check_range("tripod.z_[min|max]_mm", *self.z_range, "mm", (-10.0, 10.0))
        _check_range("tripod.psi_[min|max]_deg", *self.psi_range, "deg", (-math.pi, math.pi))
        _check_range("tripod.theta_[min|max]_deg", *self.theta_range, "deg", (-math.pi, math.pi))
        _check_range(
            "tripod.phi_[min|max]_deg", *self.phi_range, "deg", (-math.pi / 2, math.pi / 2)
        )


@dataclass(frozen=True)
class TurntableParams:
    """The tilting plate carrying the tripod's base: a box in frame 1 whose top face is the
    base plane z1 = 0 (the paper checks the serial arm against its faces, Section 8).
    Not dimensioned in the paper."""

    size_x: float = 900 * MM
    size_y: float = 900 * MM
    thickness: float = 40 * MM
    centre_x: float = 0.0  # centre of the plate in frame 1 [m]
    centre_y: float = 0.0

    def __post_init__(self) -> None:
        for name in ("size_x", "size_y", "thickness"):
            _check_positive(f"turntable.{name}_mm", getattr(self, name))
        _check_finite("turntable.centre_x_mm", self.centre_x, "mm")
        _check_finite("turntable.centre_y_mm", self.centre_y, "mm")

    def box_frame1(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """(lo, hi) corners of the plate in frame 1 [m]."""
        lo = (self.centre_x - self.size_x / 2, self.centre_y - self.size_y / 2, -self.thickness)
        hi = (self.centre_x + self.size_x / 2, self.centre_y + self.size_y / 2, 0.0)
        return lo, hi


@dataclass(frozen=True)
class SerialParams:
    """The planar 3-link arm (paper Section 7) and how it is mounted in the cell.

    Mounting convention (the paper leaves it open): the base joint A' sits at
    (x_s, y_s, base_height) in frame 0; the arm moves in the vertical plane through A'
    whose horizontal unit vector is u = (cos a, sin a, 0), a = lambda_sign·λ + plane_offset;
    eqs (54)-(55) give a joint point as A' + f1·u + f2·Z0 (θ1 measured from the horizontal).
    lambda_sign = -1 reads λ as the turn of the tripod's frame relative to the serial
    platform's (clockwise seen from +Z); see README "Notes on the paper".
    """

    link_lengths: tuple[float, float, float] = (400 * MM, 265 * MM, 35 * MM)
    joint_min: tuple[float, float, float] = (30 * DEG, 30 * DEG, -180 * DEG)
    joint_max: tuple[float, float, float] = (60 * DEG, 60 * DEG, 180 * DEG)
    link_diameter: float = 30 * MM
    base_height: float = -235 * MM
    plane_offset: float = 0.0
    lambda_sign: int = -1

    def __post_init__(self) -> None:
        if len(self.link_lengths) != 3:
            raise ConfigError(
                f"serial.link_lengths_mm: need 3 lengths, got {len(self.link_lengths)}"
            )
        for i, s in enumerate(self.link_lengths):
            _check_positive(f"serial.link_lengths_mm[{i}]", s)
        for name in ("joint_min", "joint_max"):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f"serial.{name}_deg: need 3 angles")
        for i in range(3):
            _check_range(
                f"serial.joint_[min|max]_deg[{i}]",
                self.joint_min[i],
                self.joint_max[i],
                "deg",
                (-math.pi, math.pi),
            )
        _check_positive("serial.link_diameter_mm", self.link_diameter)
        _check_finite("serial.base_height_mm", self.base_height, "mm")
        _check_finite("serial.plane_offset_deg", self.plane_offset, "deg")
        if self.lambda_sign not in (-1, 1):
            raise ConfigError(f"serial.lambda_sign = {self.lambda_sign!r}: must be -1 or +1")


@dataclass(frozen=True)
class Box:
    """Axis-aligned box in frame 0 (an obstacle) [m]."""

    name: str
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]

    def __post_init__(self) -> None:
        for k in range(3):
            _check_finite(f"obstacles[{self.name}].min_mm[{k}]", self.lo[k], "mm")
            _check_finite(f"obstacles[{self.name}].max_mm[{k}]", self.hi[k], "mm")
            if not self.lo[k] < self.hi[k]:
                raise ConfigError(
                    f"obstacles[{self.name}]: min_mm[{k}] = {_fmt(self.lo[k], 'mm')} must be"
                    f" < max_mm[{k}] = {_fmt(self.hi[k], 'mm')}"
                )


@dataclass(frozen=True)
class Configuration:
    """One pose of the whole cell (SI). Field order is :data:`Q_FIELDS`."""

    z: float = 500 * MM
    psi: float = 0.0
    theta: float = 0.0
    phi: float = 0.0
    theta1: float = 45 * DEG
    theta2: float = 45 * DEG
    theta3: float = 0.0
    x_s: float = -300 * MM
    y_s: float = -200 * MM
    lam: float = 150 * DEG

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            unit = Q_UNITS[Q_FIELDS.index(f.name)]
            _check_finite(f"pose.{f.name}", v, unit)
            lo, hi = Q_DOMAIN[f.name]
            if not lo <= v <= hi:
                raise ConfigError(
                    f"pose.{f.name} = {_fmt(v, unit)}: outside [{_fmt(lo, unit)}, "
                    f"{_fmt(hi, unit)}], where the kinematics are computed (an angle: use an "
                    "equivalent one)"
                )

    def as_array(self) -> np.ndarray:
        """(10,) float64 in :data:`Q_FIELDS` order."""
        return np.array([getattr(self, n) for n in Q_FIELDS], dtype=np.float64)

    @classmethod
    def from_array(cls, q: Sequence[float]) -> Configuration:
        q = [float(v) for v in q]
        if len(q) != N_Q:
            raise ConfigError(f"configuration: need {N_Q} values {Q_FIELDS}, got {len(q)}")
        return cls(**dict(zip(Q_FIELDS, q, strict=True)))

    def replace(self, **changes: float) -> Configuration:
        d = asdict(self)
        unknown = set(changes) - set(d)
        if unknown:
            raise ConfigError(f"configuration: unknown field(s) {sorted(unknown)}")
        d.update(changes)
        return Configuration(**d)


@dataclass(frozen=True)
class NamedPose:
    name: str
    config: Configuration
    expect: str = ""  # optional expected outcome, e.g. "links", "free", "turntable"


@dataclass(frozen=True)
class PlacementRanges:
    """Slider / placement-map ranges of the serial platform (SI)."""

    x_range: tuple[float, float] = (-1000 * MM, 1000 * MM)
    y_range: tuple[float, float] = (-1000 * MM, 1000 * MM)
    lam_range: tuple[float, float] = (-180 * DEG, 180 * DEG)

    def __post_init__(self) -> None:
        _check_range("placement.x_[min|max]_mm", *self.x_range, "mm", (-100.0, 100.0))
        _check_range("placement.y_[min|max]_mm", *self.y_range, "mm", (-100.0, 100.0))
        _check_range(
            "placement.lambda_[min|max]_deg", *self.lam_range, "deg", (-2 * math.pi, 2 * math.pi)
        )


@dataclass(frozen=True)
class CoveringSettings:
    """Accuracy of the coverings (paper: δ = 5 mm, φ step 2°)."""

    delta: float = 5 * MM
    angle_scale: float = 100 * MM  # metres per radian when comparing box edges (mm vs rad)
    phi_step: float = 2 * DEG

    def __post_init__(self) -> None:
        _check_positive("covering.delta_mm", self.delta)
        if self.delta > 0.2:
            raise ConfigError(f"covering.delta_mm = {_fmt(self.delta, 'mm')}: must be <= 200 mm")
        _check_positive("covering.angle_scale_mm_per_rad", self.angle_scale)
        _check_positive("covering.phi_step_deg", self.phi_step, "deg")


@dataclass(frozen=True)
class Scene:
    """A whole cell: both robots, the turntable, obstacles, the current pose, named poses."""

    name: str = "scene"
    tripod: TripodParams = field(default_factory=TripodParams)
    turntable: TurntableParams = field(default_factory=TurntableParams)
    serial: SerialParams = field(default_factory=SerialParams)
    placement_ranges: PlacementRanges = field(default_factory=PlacementRanges)
    pose: Configuration = field(default_factory=Configuration)
    poses: tuple[NamedPose, ...] = ()
    obstacles: tuple[Box, ...] = ()
    covering: CoveringSettings = field(default_factory=CoveringSettings)

    def __post_init__(self) -> None:
        names = [p.name for p in self.poses]
        if len(set(names)) != len(names):
            raise ConfigError(f"poses: duplicate names in {names}")
        onames = [b.name for b in self.obstacles]
        if len(set(onames)) != len(onames):
            raise ConfigError(f"obstacles: duplicate names in {onames}")

    def pose_named(self, name: str) -> Configuration:
        for p in self.poses:
            if p.name == name:
                return p.config
        raise KeyError(f"no pose named {name!r}; known: {[p.name for p in self.poses]}")

    def pose_ranges(self) -> tuple[tuple[float, float, str], ...]:
        """Allowed (lo, hi, scene keys) of every configuration field, SI, in
        :data:`Q_FIELDS` order: the tripod's z / ψ / θ / φ ranges, the serial joint limits,
        the placement ranges."""
        tp, ss, pr = self.tripod, self.serial, self.placement_ranges
        return (
            (*tp.z_range, "tripod.z_[min|max]_mm"),
            (*tp.psi_range, "tripod.psi_[min|max]_deg"),
            (*tp.theta_range, "tripod.theta_[min|max]_deg"),
            (*tp.phi_range, "tripod.phi_[min|max]_deg"),
            *((ss.joint_min[i], ss.joint_max[i], f"serial.joint_[min|max]_deg[{i}]")
              for i in range(3)),
            (*pr.x_range, "placement.x_[min|max]_mm"),
            (*pr.y_range, "placement.y_[min|max]_mm"),
            (*pr.lam_range, "placement.lambda_[min|max]_deg"),
        )  # fmt: skip

    def check_pose(self, config: Configuration, where: str = "pose", names=None) -> None:
        """Raise ConfigError if a field of ``config`` lies outside :meth:`pose_ranges`
        (slack :data:`RANGE_TOL` m or rad, so values written in mm / deg round-trip).

        The message names the field as ``names[field]`` (default ``<where>.<field>``), its
        value and the range in mm / deg, and the scene keys of the range."""
        for f, (lo, hi, keys) in zip(Q_FIELDS, self.pose_ranges(), strict=True):
            v = getattr(config, f)
            if lo - RANGE_TOL <= v <= hi + RANGE_TOL:
                continue
            unit = Q_UNITS[Q_FIELDS.index(f)]
            name = (names or {}).get(f, f"{where}.{f}")
            raise ConfigError(
                f"{name} = {to_edge_units(f, v):g} {unit}: outside the scene's range "
                f"[{to_edge_units(f, lo):g}, {to_edge_units(f, hi):g}] {unit} ({keys}; "
                "--no-range-check / range_check=False to compute it anyway)"
            )

    def geometry_hash(self, *parts: str) -> str:
        """sha256 (16 hex digits) of the named parameter groups ('tripod', 'serial',
        'turntable', 'covering', ...): results files record it to detect staleness."""
        parts = parts or ("tripod", "turntable", "serial", "covering")
        payload = {p: asdict(getattr(self, p)) for p in parts}
        text = json.dumps(payload, sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:16]
