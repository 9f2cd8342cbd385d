"""Scene files (TOML) <-> :class:`kinematics.params.Scene`.

Every key carries its unit (``_mm``, ``_deg``); values are converted to SI here and
nowhere else. Unknown keys, wrong types, NaN and out-of-range values raise
:class:`~kinematics.params.ConfigError` naming the key (with its table), its unit and the
allowed range. See ``assets/scenes/paper.toml`` for a complete, commented example.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

from .params import (
    DEG,
    MM,
    Box,
    ConfigError,
    Configuration,
    CoveringSettings,
    NamedPose,
    PlacementRanges,
    Scene,
    SerialParams,
    TripodParams,
    TurntableParams,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SCHEMA_VERSION = 1
ASSETS = Path(__file__).resolve().parents[1] / "assets"
DEFAULT_SCENE = ASSETS / "scenes" / "paper.toml"

_POSE_KEYS = {
    "z_mm": ("z", MM),
    "psi_deg": ("psi", DEG),
    "theta_deg": ("theta", DEG),
    "phi_deg": ("phi", DEG),
    "theta1_deg": ("theta1", DEG),
    "theta2_deg": ("theta2", DEG),
    "theta3_deg": ("theta3", DEG),
    "x_mm": ("x_s", MM),
    "y_mm": ("y_s", MM),
    "lambda_deg": ("lam", DEG),
}


class _Table:
    """A TOML table being consumed key by key; leftovers are unknown keys."""

    def __init__(self, name: str, data: Any):
        if not isinstance(data, dict):
            raise ConfigError(f"[{name}]: expected a table, got {type(data).__name__}")
        self.name = name
        self.data = dict(data)

    def num(self, key: str, default: float | None = None) -> float:
        full = f"{self.name}.{key}"
        if key not in self.data:
            if default is None:
                raise ConfigError(f"{full}: missing (required)")
            return default
        v = self.data.pop(key)
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"{full}: expected a number, got {v!r}")
        if not math.isfinite(v):
            raise ConfigError(f"{full} = {v!r}: must be finite")
        return float(v)

    def nums(self, key: str, n: int, default: tuple[float, ...] | None) -> tuple[float, ...]:
        full = f"{self.name}.{key}"
        if key not in self.data:
            if default is None:
                raise ConfigError(f"{full}: missing (required, a list of {n} numbers)")
            return default
        v = self.data.pop(key)
        if not isinstance(v, list) or len(v) != n:
            raise ConfigError(f"{full}: expected a list of {n} numbers, got {v!r}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise ConfigError(f"{full}[{i}] = {x!r}: expected a finite number")
            out.append(float(x))
        return tuple(out)

    def text(self, key: str, default: str = "") -> str:
        if key not in self.data:
            return default
        v = self.data.pop(key)
        if not isinstance(v, str):
            raise ConfigError(f"{self.name}.{key}: expected a string, got {v!r}")
        return v

    def done(self) -> None:
        if self.data:
            raise ConfigError(
                f"[{self.name}]: unknown key(s) {sorted(self.data)}; check the spelling and "
                "the unit suffix (_mm, _deg)"
            )


def _integral(name: str, v: float) -> int:
    """int(v), refusing a fractional v (int() would silently truncate it)."""
    if v != int(v):
        raise ConfigError(f"{name} = {v!r}: must be an integer")
    return int(v)


def _wrap(name: str, fn, *args, **kw):
    """Construct a params dataclass, prefixing its error with the table name if needed."""
    try:
        return fn(*args, **kw)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # pragma: no cover - defensive
        raise ConfigError(f"[{name}]: {exc}") from exc


def _pose(table: _Table, base: Configuration) -> Configuration:
    changes = {}
    for key, (fld, unit) in _POSE_KEYS.items():
        if key in table.data:
            changes[fld] = table.num(key) * unit
    return base.replace(**changes)


def scene_from_dict(data: dict, *, source: str = "<dict>") -> Scene:
    """Build a validated Scene from parsed TOML data (units at the edge, SI out)."""
    top = _Table(source, data)
    version = top.num("schema_version", SCHEMA_VERSION)
    if version != SCHEMA_VERSION:
        raise ConfigError(
            f"{source}: schema_version = {version:g}, this program reads {SCHEMA_VERSION}"
        )
    name = top.text("name", Path(source).stem)

    t = _Table("tripod", top.data.pop("tripod", {}))
    d = TripodParams()
    tripod = _wrap(
        "tripod",
        TripodParams,
        base_radius=t.num("base_radius_mm", d.base_radius / MM) * MM,
        platform_radius=t.num("platform_radius_mm", d.platform_radius / MM) * MM,
        tool_offset=t.num("tool_offset_mm", d.tool_offset / MM) * MM,
        leg_min=t.num("leg_min_mm", d.leg_min / MM) * MM,
        leg_max=t.num("leg_max_mm", d.leg_max / MM) * MM,
        link_diameter=t.num("link_diameter_mm", d.link_diameter / MM) * MM,
        base_offset_x=t.num("base_offset_x_mm", d.base_offset_x / MM) * MM,
        base_offset_y=t.num("base_offset_y_mm", d.base_offset_y / MM) * MM,
        joint_angle_min=t.num("joint_angle_min_deg", d.joint_angle_min / DEG) * DEG,
        joint_angle_max=t.num("joint_angle_max_deg", d.joint_angle_max / DEG) * DEG,
        det_sign=_integral("tripod.det_j_sign", t.num("det_j_sign", d.det_sign)),
        z_range=(
            t.num("z_min_mm", d.z_range[0] / MM) * MM,
            t.num("z_max_mm", d.z_range[1] / MM) * MM,
        ),
        psi_range=(
            t.num("psi_min_deg", d.psi_range[0] / DEG) * DEG,
            t.num("psi_max_deg", d.psi_range[1] / DEG) * DEG,
        ),
        theta_range=(
            t.num("theta_min_deg", d.theta_range[0] / DEG) * DEG,
            t.num("theta_max_deg", d.theta_range[1] / DEG) * DEG,
        ),
        phi_range=(
            t.num("phi_min_deg", d.phi_range[0] / DEG) * DEG,
            t.num("phi_max_deg", d.phi_range[1] / DEG) * DEG,
        ),
    )  # fmt: skip
    t.done()

    tt = _Table("turntable", top.data.pop("turntable", {}))
    dt = TurntableParams()
    turntable = _wrap(
        "turntable",
        TurntableParams,
        size_x=tt.num("size_x_mm", dt.size_x / MM) * MM,
        size_y=tt.num("size_y_mm", dt.size_y / MM) * MM,
        thickness=tt.num("thickness_mm", dt.thickness / MM) * MM,
        centre_x=tt.num("centre_x_mm", dt.centre_x / MM) * MM,
        centre_y=tt.num("centre_y_mm", dt.centre_y / MM) * MM,
    )
    tt.done()

    s = _Table("serial", top.data.pop("serial", {}))
    ds = SerialParams()
    serial = _wrap(
        "serial",
        SerialParams,
        link_lengths=tuple(
            v * MM for v in s.nums("link_lengths_mm", 3, tuple(x / MM for x in ds.link_lengths))
        ),
        joint_min=tuple(
            v * DEG for v in s.nums("joint_min_deg", 3, tuple(x / DEG for x in ds.joint_min))
        ),
        joint_max=tuple(
            v * DEG for v in s.nums("joint_max_deg", 3, tuple(x / DEG for x in ds.joint_max))
        ),
        link_diameter=s.num("link_diameter_mm", ds.link_diameter / MM) * MM,
        base_height=s.num("base_height_mm", ds.base_height / MM) * MM,
        plane_offset=s.num("plane_offset_deg", ds.plane_offset / DEG) * DEG,
        lambda_sign=_integral("serial.lambda_sign", s.num("lambda_sign", ds.lambda_sign)),
    )
    s.done()

    pl = _Table("placement", top.data.pop("placement", {}))
    dr = PlacementRanges()
    ranges = _wrap(
        "placement",
        PlacementRanges,
        x_range=(
            pl.num("x_min_mm", dr.x_range[0] / MM) * MM,
            pl.num("x_max_mm", dr.x_range[1] / MM) * MM,
        ),
        y_range=(
            pl.num("y_min_mm", dr.y_range[0] / MM) * MM,
            pl.num("y_max_mm", dr.y_range[1] / MM) * MM,
        ),
        lam_range=(
            pl.num("lambda_min_deg", dr.lam_range[0] / DEG) * DEG,
            pl.num("lambda_max_deg", dr.lam_range[1] / DEG) * DEG,
        ),
    )  # fmt: skip
    # the current placement lives in [placement] too (x_mm, y_mm, lambda_deg), checked here
    # so that an error names placement.<key>
    place_keys = {k: pl.num(k) for k in ("x_mm", "y_mm", "lambda_deg") if k in pl.data}
    pl.done()

    pt = _Table("pose", top.data.pop("pose", {}))
    pt.data.update({k: v for k, v in place_keys.items() if k not in pt.data})
    pose = _pose(pt, Configuration())
    pt.done()

    poses = []
    raw_poses = top.data.pop("poses", [])
    if not isinstance(raw_poses, list):
        raise ConfigError("[[poses]]: expected an array of tables")
    for i, raw in enumerate(raw_poses):
        pt = _Table(f"poses[{i}]", raw)
        pname = pt.text("name", f"pose {i}")
        expect = pt.text("expect", "")
        poses.append(NamedPose(pname, _pose(pt, pose), expect))
        pt.done()

    obstacles = []
    raw_obst = top.data.pop("obstacles", [])
    if not isinstance(raw_obst, list):
        raise ConfigError("[[obstacles]]: expected an array of tables")
    for i, raw in enumerate(raw_obst):
        ot = _Table(f"obstacles[{i}]", raw)
        oname = ot.text("name", f"obstacle{i}")
        lo = tuple(v * MM for v in ot.nums("min_mm", 3, None))
        hi = tuple(v * MM for v in ot.nums("max_mm", 3, None))
        obstacles.append(_wrap(f"obstacles[{i}]", Box, oname, lo, hi))
        ot.done()

    ct = _Table("covering", top.data.pop("covering", {}))
    dc = CoveringSettings()
    covering = _wrap(
        "covering",
        CoveringSettings,
        delta=ct.num("delta_mm", dc.delta / MM) * MM,
        angle_scale=ct.num("angle_scale_mm_per_rad", dc.angle_scale / MM) * MM,
        phi_step=ct.num("phi_step_deg", dc.phi_step / DEG) * DEG,
    )
    ct.done()
    top.done()
    return Scene(
        name=name,
        tripod=tripod,
        turntable=turntable,
        serial=serial,
        placement_ranges=ranges,
        pose=pose,
        poses=tuple(poses),
        obstacles=tuple(obstacles),
        covering=covering,
    )


def load_scene(path: str | Path | None = None) -> Scene:
    """Read and validate a scene file (default: the paper's scene in assets/)."""
    path = Path(path) if path is not None else DEFAULT_SCENE
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"scene file not found: {path}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from exc
    return scene_from_dict(data, source=str(path))


def configuration_to_edge(c: Configuration) -> dict[str, float]:
    """Configuration -> {key_mm/deg: value} as written in scene files."""
    out = {}
    for key, (fld, unit) in _POSE_KEYS.items():
        out[key] = getattr(c, fld) / unit
    return out
