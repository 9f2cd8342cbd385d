"""Registrars of the subcommands other than ``check``: each adds its parser and imports the
code it runs only when it runs (so ``multirobot check`` does not import viser)."""

from __future__ import annotations

import argparse


def _view(sub: argparse._SubParsersAction) -> None:
    from .cli import add_scene_argument

    p = sub.add_parser("view", help="interactive 3-D viewer in the browser (viser)")
    add_scene_argument(p)
    p.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 = any free)")
    p.add_argument("--layers", default=None, help="directory of covering layers")
    p.add_argument("--pose", default=None, help="start at a named pose of the scene file")
    p.add_argument(
        "--once",
        action="store_true",
        help="build the scene, run one interference update, print a summary and exit",
    )

    def run(args):
        from .app import run_from_args

        return run_from_args(args)

    p.set_defaults(func=run)


class TqdmProgress:
    """A ``progress(fraction, message)`` callable drawing a tqdm bar (0-100 %)."""

    def __init__(self, desc: str, disable: bool = False):
        from tqdm import tqdm

        self.bar = tqdm(total=100, desc=desc, unit="%", disable=disable, leave=False)
        self.done = 0

    def __call__(self, fraction: float, message: str) -> None:
        pct = int(round(100 * min(max(fraction, 0.0), 1.0)))
        if pct > self.done:
            self.bar.update(pct - self.done)
            self.done = pct
        self.bar.set_postfix_str(message[:40])

    def close(self) -> None:
        self.bar.close()


def _covering(sub: argparse._SubParsersAction) -> None:
    from .cli import add_scene_argument

    p = sub.add_parser(
        "covering",
        help="compute workspaces and technological areas (nonuniform coverings), write layers",
    )
    add_scene_argument(p)
    p.add_argument("--robot", choices=("tripod", "serial", "all"), default="all")
    p.add_argument("--out", default=None, help="directory (default assets/coverings/<scene>/)")
    p.add_argument("--delta-mm", type=float, help="accuracy δ [mm] (scene: covering.delta_mm)")
    p.add_argument("--angle-limit-deg", type=float,
                   help="ψ, θ ∈ ±this [deg] (scene: tripod.psi/theta ranges)")  # fmt: skip
    p.add_argument(
        "--det-sign",
        type=int,
        choices=(-1, 0, 1),
        help="required sign of det J; 0 = ignore singularities (needs --out)",
    )
    p.add_argument("--no-joint-angles", action="store_true",
                   help="ignore the joint-angle limits (eq. 29) (needs --out)")  # fmt: skip
    p.add_argument("--no-sweep", action="store_true", help="skip the φ-swept layers")
    p.add_argument("--stl", action="store_true", help="also export every layer as STL (mm)")
    p.add_argument("--ply", action="store_true", help="also export voxel centres as PLY (mm)")
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    def run(args):
        import dataclasses
        import json
        from pathlib import Path

        from coverings.export import export_ply_points, export_stl
        from coverings.layers import compute_and_save
        from coverings.store import LAYERS, default_directory
        from kinematics.params import DEG, MM, ConfigError

        from .cli import _load

        scene = _load(args)
        tp, cov = scene.tripod, scene.covering
        if args.delta_mm is not None:
            cov = dataclasses.replace(cov, delta=args.delta_mm * MM)
        if args.angle_limit_deg is not None:
            a = args.angle_limit_deg * DEG
            tp = dataclasses.replace(tp, psi_range=(-a, a), theta_range=(-a, a))
        if args.det_sign:
            tp = dataclasses.replace(tp, det_sign=args.det_sign)
        scene = dataclasses.replace(scene, tripod=tp, covering=cov)
        constraints = None
        if args.det_sign == 0 or args.no_joint_angles:
            # constraints that differ from the scene's are not part of the files' parameter
            # hash: never let them overwrite the scene's own layers
            if not args.out:
                raise ConfigError("--det-sign 0 / --no-joint-angles need an explicit --out DIR")
            from coverings.tripod_constraints import TripodConstraints

            constraints = TripodConstraints(
                tp, det_sign=0 if args.det_sign == 0 else tp.det_sign,
                joint_angles=not args.no_joint_angles,
            )  # fmt: skip
        names = [
            n for n in LAYERS
            if (args.robot == "all" or n.startswith(args.robot))
            and not (args.no_sweep and n.endswith("_swept"))
        ]  # fmt: skip
        out = Path(args.out) if args.out else default_directory(scene)
        bar = TqdmProgress(f"covering {scene.name}", disable=args.quiet)
        try:
            layers = compute_and_save(scene, names, out, progress=bar, constraints=constraints)
        finally:
            bar.close()
        report = {}
        for name, layer in layers.items():
            f = layer.figures()
            planar = layer.frame == "serial"
            d = layer.delta
            unit = (d * d / MM**2) if planar else (d**3 / MM**3)
            key = "mm2" if planar else "mm3"
            report[name] = {
                "frame": layer.frame,
                f"certain_{key}": f["inner_voxels"] * unit,
                f"possible_{key}": (f["inner_voxels"] + f["boundary_voxels"]) * unit,
                "voxels": [f["inner_voxels"], f["boundary_voxels"]],
            }
            if args.stl:
                export_stl(layer.possible, out / f"{name}.possible.stl")
                if layer.inner.count:
                    export_stl(layer.inner, out / f"{name}.inner.stl")
            if args.ply:
                export_ply_points(layer.possible, out / f"{name}.ply")
        if args.json:
            print(json.dumps(report, indent=2, ensure_ascii=False))  # noqa: T201
        else:
            lines = [f"layers written to {out} (δ = {scene.covering.delta / MM:g} mm)"]
            for name, r in report.items():
                key = "mm2" if "certain_mm2" in r else "mm3"
                c, pz = r[f"certain_{key}"], r[f"possible_{key}"]
                e = 2 if key == "mm2" else 3
                lines.append(
                    f"  {name:<24} certain {c:14.6g} {key}  possible {pz:14.6g} {key}"
                    f"  ({c * 1e-3**e:.4g} .. {pz * 1e-3**e:.4g} m{'²' if e == 2 else '³'})"
                )
            print("\n".join(lines))  # noqa: T201
        return 0

    p.set_defaults(func=run)


REGISTRARS = [_view, _covering]
