"""``multirobot``: the command line. A thin shell over the packages; each subcommand's
defaults come from the scene file (default: the paper's scene, assets/scenes/paper.toml).

Units at this edge: millimetres and degrees (option names say which); SI inside.
Exit codes: 0 ok, 1 the checked thing collides / is unsafe, 2 bad input.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import logging
import math
import sys
from collections.abc import Callable, Sequence

from kinematics.params import (
    MM,
    Q_DOMAIN,
    Q_FIELDS,
    Q_UNITS,
    ConfigError,
    Configuration,
    from_edge_units,
    to_edge_units,
)

log = logging.getLogger("multirobot")

_POSE_OPTS = {
    "z": "z-mm",
    "psi": "psi-deg",
    "theta": "theta-deg",
    "phi": "phi-deg",
    "theta1": "theta1-deg",
    "theta2": "theta2-deg",
    "theta3": "theta3-deg",
    "x_s": "x-mm",
    "y_s": "y-mm",
    "lam": "lambda-deg",
}


# ---------------------------------------------------------------------- option types
# argparse calls these while parsing, so a bad value exits 2 ("argument --x: ...") before
# any heavy start-up; every numeric option of every command uses one of them.


def _interval(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    left = "(-inf" if lo is None else ("(" if lo_open else "[") + f"{lo:g}"
    right = "inf)" if hi is None else f"{hi:g}" + (")" if hi_open else "]")
    return f"{left}, {right}"


def number(
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
    note: str = "",
) -> Callable[[str], float]:
    """argparse type: a finite float in the interval [lo, hi] (ends open on request);
    its error message gives the unit and the allowed values."""
    unit_s = f" {unit}" if unit else ""
    allowed = f"allowed: a finite number in {_interval(lo, hi, lo_open, hi_open)}{unit_s}"
    allowed += f" ({note})" if note else ""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number; {allowed}") from None
        bad = not math.isfinite(v)
        bad = bad or (lo is not None and (v <= lo if lo_open else v < lo))
        bad = bad or (hi is not None and (v >= hi if hi_open else v > hi))
        if bad:
            raise argparse.ArgumentTypeError(f"{text}{unit_s}: {allowed}")
        return v

    parse.__name__ = "number"
    return parse


def integer(lo: int | None = None, hi: int | None = None, note: str = "") -> Callable[[str], int]:
    """argparse type: an integer in [lo, hi]; the message gives the allowed values."""
    allowed = f"allowed: an integer in {_interval(lo, hi, False, False)}"
    allowed += f" ({note})" if note else ""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer; {allowed}") from None
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{text}: {allowed}")
        return v

    parse.__name__ = "integer"
    return parse


#: --port: a TCP port, 0 = any free one
port_number = integer(0, 65535, "0 = any free port")

_HOST_ALLOWED = (
    "allowed: an IPv4 or IPv6 address of this machine (127.0.0.1, 0.0.0.0 = every "
    "interface, ::1, ::) or localhost"
)


def host_address(text: str) -> str:
    """argparse type: an IP address literal or ``localhost`` (a name would need a DNS
    look-up, which can hang without a network)."""
    if text == "localhost":
        return text
    try:
        ipaddress.ip_address(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an IP address; {_HOST_ALLOWED}"
        ) from None
    return text


def check_bind(host: str, port: int | None, default_port: int) -> int:
    """Bind a probe socket to ``host:port`` and close it: a host that is not this machine's
    or a port in use raises ConfigError at once (viser would retry or wait, and an
    explicit port would silently become the next one). ``port`` None = the default, which
    may move to the next free port (the URL printed says where). Returns the port to use."""
    import errno
    import socket

    want = default_port if port is None else port
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as sock:
        # as asyncio's server does: a port left in TIME_WAIT by a stopped viewer is free
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, want))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                if port is None:
                    return want  # the default port: viser takes the next free one
                raise ConfigError(
                    f"--port {port}: in use on {host}; allowed: a free port in [1, 65535], "
                    "or 0 for any free port"
                ) from None
            raise ConfigError(
                f"--host {host}: cannot bind ({exc.strerror}); {_HOST_ALLOWED}"
            ) from None
    return want


def add_range_check_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--no-range-check",
        dest="range_check",
        action="store_false",
        help="accept poses outside the scene's ranges (joint limits, ψ/θ/φ/z ranges, "
        "placement ranges), for studies beyond them",
    )


def add_scene_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scene", nargs="?", default=None, help="scene TOML file (default: the paper's scene)"
    )


def add_pose_arguments(p: argparse.ArgumentParser) -> None:
    """--pose NAME and one option per configuration field, in mm / deg."""
    p.add_argument("--pose", help="start from a named pose of the scene file ([[poses]] name)")
    for fld, opt in _POSE_OPTS.items():
        unit = Q_UNITS[Q_FIELDS.index(fld)]
        lo, hi = (to_edge_units(fld, v) for v in Q_DOMAIN[fld])
        p.add_argument(
            f"--{opt}", dest=fld, help=f"{fld} [{unit}]",
            type=number(unit, lo, hi, note="the scene's range applies unless --no-range-check"),
        )  # fmt: skip
    add_range_check_argument(p)


#: configuration field -> the option that sets it, as error messages name it
POSE_OPTION_NAMES = {fld: f"--{opt}" for fld, opt in _POSE_OPTS.items()}


def pose_from_args(scene, args) -> Configuration:
    """The scene's pose, or a named one, overridden by explicit options (edge units);
    outside the scene's ranges it raises ConfigError naming the option, unless
    ``--no-range-check``."""
    base = scene.pose
    if getattr(args, "pose", None):
        try:
            base = scene.pose_named(args.pose)
        except KeyError as exc:
            raise ConfigError(str(exc.args[0])) from None
    changes = {
        fld: from_edge_units(fld, getattr(args, fld))
        for fld in _POSE_OPTS
        if getattr(args, fld, None) is not None
    }
    cfg = base.replace(**changes)
    if getattr(args, "range_check", True):
        scene.check_pose(cfg, names=POSE_OPTION_NAMES)
    return cfg


def _load(args):
    from kinematics.config import load_scene

    return load_scene(args.scene, range_check=getattr(args, "range_check", True))


def require_finite(what: str, *values) -> None:
    """Raise ConfigError when a result is not finite (never print NaN as a number)."""
    import numpy as np

    for v in values:
        if not np.isfinite(np.asarray(v, dtype=np.float64)).all():
            raise ConfigError(f"{what}: the result is not a finite number at this input")


# ---------------------------------------------------------------------------------- check


def cmd_check(args) -> int:
    """Interference and tripod limits of one pose (Section 8, problem 1)."""
    import numpy as np

    from kinematics.interference import check_detail
    from kinematics.limits import tripod_limits
    from kinematics.model import CellModel

    scene = _load(args)
    cfg = pose_from_args(scene, args)
    model = CellModel.from_scene(scene)
    q = cfg.as_array()[None, :]
    rep = check_detail(model, q)[0]
    lim = tripod_limits(scene.tripod, q)
    if not all(np.isfinite(a).all() for a in (rep.clearance, lim.legs, lim.det)):
        raise ConfigError(
            f"the kinematics are undefined at ψ = {to_edge_units('psi', cfg.psi):g} deg, "
            f"θ = {to_edge_units('theta', cfg.theta):g} deg (cos ψ·cos θ = -1: α of eq. 1 is "
            "0/0); no clearance to report"
        )
    colliding = rep.colliding
    imin = rep.min_index
    result = {
        "scene": scene.name,
        "pose": {opt: to_edge_units(f, getattr(cfg, f)) for f, opt in _POSE_OPTS.items()},
        "collides": bool(colliding),
        "colliding_pairs": [
            {"pair": rep.names[p], "clearance_mm": rep.clearance[p] / MM} for p in colliding
        ],
        "min_clearance_mm": float(rep.clearance[imin] / MM),
        "min_pair": rep.names[imin],
        "closest_points_mm": (rep.closest[imin] / MM).tolist(),
        "tripod_limits_ok": bool(lim.ok[0]),
        "tripod_limit_violations": lim.explain(0, scene.tripod),
        "leg_lengths_mm": (lim.legs[0] / MM).tolist(),
        "det_j": float(lim.det[0]),  # [m²/rad²] (columns z, θ, ψ)
    }
    if args.all_pairs:
        result["pairs"] = [
            {"pair": rep.names[p], "clearance_mm": float(rep.clearance[p] / MM)}
            for p in range(len(rep.names))
        ]
    if args.json:
        print(json.dumps(result, indent=2, ensure_ascii=False))  # noqa: T201
    else:
        out = [f"scene {scene.name}: " + ", ".join(f"{k}={v:g}" for k, v in result["pose"].items())]
        if colliding:
            out.append(f"COLLISION: {len(colliding)} pair(s) intersect")
            for c in result["colliding_pairs"]:
                out.append(f"  {c['pair']:<24} clearance {c['clearance_mm']:9.3f} mm")
        else:
            out.append("no link intersection")
        out.append(
            f"minimum clearance {result['min_clearance_mm']:.3f} mm between {result['min_pair']}"
        )
        legs = ", ".join(f"{v:.1f}" for v in result["leg_lengths_mm"])
        out.append(f"legs [{legs}] mm, det J = {result['det_j']:.4g} m²/rad²")
        if result["tripod_limit_violations"]:
            out.append("tripod limits violated:")
            out.extend("  " + v for v in result["tripod_limit_violations"])
        else:
            out.append("tripod limits ok")
        if args.all_pairs:
            out.append("all pairs:")
            for c in result["pairs"]:
                out.append(f"  {c['pair']:<24} {c['clearance_mm']:10.3f} mm")
        print("\n".join(out))  # noqa: T201
    return 1 if colliding else 0


# ---------------------------------------------------------------------------------- main


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="multirobot",
        description="Workspaces, technological areas and link interference of a tripod + "
        "serial-arm cell (Behera et al., Appl. Sci. 2021).",
    )
    ap.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = ap.add_subparsers(dest="command", required=True)

    from . import cell

    p = sub.add_parser(
        "check", help="link interference of one pose, any scene (tripod limits: paper's cell)"
    )
    add_scene_argument(p)
    add_pose_arguments(p)
    cell.add_joint_argument(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--all-pairs", action="store_true", help="list every checked pair")
    p.set_defaults(func=cell.cmd_check_any)

    for register in _registrars():
        register(sub)
    return ap


def _registrars():
    """Subcommands that live next to the code they drive (imported lazily when run)."""
    from sweep.cli import REGISTRARS as sweep_registrars

    from . import cell, subcommands, urdf_covering

    return [*subcommands.REGISTRARS, cell.register, urdf_covering.register, *sweep_registrars]


def main(argv: Sequence[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    level = logging.WARNING - 10 * args.verbose
    logging.basicConfig(
        level=max(level, logging.DEBUG), format="%(levelname)s %(name)s: %(message)s"
    )
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"multirobot: error: {exc}", file=sys.stderr)  # noqa: T201
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
