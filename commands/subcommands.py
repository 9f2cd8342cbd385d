"""Registrars of the subcommands other than ``check``: each adds its parser and imports the
code it runs only when it runs (so ``multirobot check`` does not import viser)."""

from __future__ import annotations

import argparse

from reproduce import _reproduce
from sweep.view import add_sweep_argument
from viewer.ports import DEFAULT_PORT

from .trajectory import register as _trajectory


def add_server_arguments(p: argparse.ArgumentParser) -> None:
    """--host and --port of a command that starts the viewer (checked by
    :func:`commands.cli.check_bind` before the heavy start-up)."""
    from .cli import host_address, port_number

    p.add_argument("--host", default="127.0.0.1", type=host_address,
                   help="bind address: an IP address of this machine or localhost "
                   "(default 127.0.0.1)")  # fmt: skip
    p.add_argument("--port", type=port_number, default=None,
                   help=f"port 0-65535 (0 = any free); a busy --port is an error (exit 2); "
                   f"without --port: {DEFAULT_PORT}, or the next free one if it is busy "
                   "(the printed URL says which)")  # fmt: skip


def server_port(args) -> int:
    """Check --host / --port at once (exit 2 on a bad host or a busy explicit port)."""
    from .cli import check_bind

    return check_bind(args.host, args.port, DEFAULT_PORT)


def _view(sub: argparse._SubParsersAction) -> None:
    from .cli import add_range_check_argument, add_scene_argument

    p = sub.add_parser("view", help="interactive 3-D viewer in the browser (viser)")
    add_scene_argument(p)
    add_server_arguments(p)
    p.add_argument("--layers", default=None, help="directory of covering layers")
    p.add_argument("--pose", default=None, help="start at a named pose of the scene file")
    p.add_argument(
        "--once",
        action="store_true",
        help="build the scene, run one interference update, print a summary and exit",
    )
    add_range_check_argument(p)
    add_sweep_argument(p)

    def run(args):
        port = server_port(args)  # before importing viser and compiling anything
        if args.sweep:  # the heat map of a sweep's results
            from sweep.view import run_from_args as run_sweep_view

            return run_sweep_view(args, port)
        from viewer.app import run_from_args

        return run_from_args(args, port=port)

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
    from .cli import add_scene_argument, integer, number

    p = sub.add_parser(
        "covering",
        help="compute workspaces and technological areas (nonuniform coverings), write layers",
    )
    add_scene_argument(p)
    p.add_argument("--robot", choices=("tripod", "serial", "all"), default="all")
    p.add_argument("--out", default=None, help="directory (default assets/coverings/<scene>/)")
    p.add_argument("--delta-mm", type=number("mm", 0.0, 200.0, lo_open=True),
                   help="accuracy δ [mm] (scene: covering.delta_mm)")  # fmt: skip
    p.add_argument("--angle-limit-deg", type=number("deg", 0.0, 180.0, lo_open=True),
                   help="ψ, θ ∈ ±this [deg] (scene: tripod.psi/theta ranges)")  # fmt: skip
    p.add_argument(
        "--det-sign",
        type=integer(-1, 1),
        help="required sign of det J; 0 = ignore singularities (needs --out)",
    )
    p.add_argument("--no-joint-angles", action="store_true",
                   help="ignore the joint-angle limits (eq. 29) (needs --out)")  # fmt: skip
    p.add_argument("--no-sweep", action="store_true", help="skip the φ-swept layers")
    p.add_argument("--phi-step-deg", type=number("deg", 0.0, 90.0, lo_open=True),
                   help="swept possible sets sampled at φ steps of this [deg] (the "
                   "paper's figure: 2) instead of the certified continuous sweep (needs "
                   "--out)")  # fmt: skip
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
        if args.phi_step_deg is not None:
            if not args.out:
                raise ConfigError("--phi-step-deg: a sampled sweep is not a guaranteed outer "
                                  "set; it needs an explicit --out DIR (it never replaces the "
                                  "scene's certified layers)")  # fmt: skip
            cov = dataclasses.replace(cov, phi_step=args.phi_step_deg * DEG)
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
            layers = compute_and_save(
                scene, names, out, progress=bar, constraints=constraints,
                phi_sweep="interval" if args.phi_step_deg is None else "sampled",
            )  # fmt: skip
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


#: a placement map has at most this many placements (x × y × λ)
MAX_MAP_PLACEMENTS = 10**7


def _placement(sub: argparse._SubParsersAction) -> None:
    from .cli import add_range_check_argument, add_scene_argument, number

    mm = number("mm", -1e5, 1e5)
    deg = number("deg", -3600.0, 3600.0)

    p = sub.add_parser(
        "placement",
        help="distance between the technological areas for placements (problem 2, eq. 56)",
    )
    add_scene_argument(p)
    p.add_argument("--x-mm", type=mm, help="x_s of one placement [mm]")
    p.add_argument("--y-mm", type=mm, help="y_s [mm]")
    p.add_argument("--lambda-deg", type=deg, help="λ [deg]")
    p.add_argument(
        "--pose",
        action="append",
        default=None,
        help="a named pose of the scene (repeatable); default: the Fig. 13 poses",
    )
    p.add_argument("--map", action="store_true", help="classify a grid of placements")
    p.add_argument("--x-range-mm", type=mm, nargs=3, metavar=("MIN", "MAX", "STEP"))
    p.add_argument("--y-range-mm", type=mm, nargs=3, metavar=("MIN", "MAX", "STEP"))
    p.add_argument("--lambdas-deg", type=deg, nargs="+", help="λ values of the map [deg]")
    p.add_argument(
        "--swept",
        action="store_true",
        help="tripod area swept over every φ (default: at the scene pose's φ)",
    )
    p.add_argument(
        "--certain",
        action="store_true",
        help="use certain (inner) voxels only (default: possible = inner ∪ boundary)",
    )
    p.add_argument(
        "--diagonal",
        choices=("paper", "cube"),
        default="paper",
        help="margin k·δ of eq. (56): paper √2 (default) or cube √3",
    )
    p.add_argument(
        "--criterion",
        choices=("certified", "paper"),
        default=None,
        help="certified: proven_safe / proven_intersect / undecided with evidence (default for "
        "placements); paper: condition (56) on the voxel sets, safe / possible / intersect "
        "(default for --map; --map --criterion certified gives the proven map)",
    )
    p.add_argument(
        "--refine",
        action="store_true",
        help="certified criterion: settle undecided verdicts by bisection of the covering "
        "boxes near the closest pair (budget: 200 000 boxes or 2 s per placement) and a "
        "longer witness search",
    )
    p.add_argument("--layers", default=None, help="directory of covering layers")
    p.add_argument("--out", default="out", help="directory for the map files (default ./out)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quiet", action="store_true", help="no progress bar")  # fmt: skip
    add_range_check_argument(p)
    from .cell_placement import add_arguments

    add_arguments(p)  # any cell: --robots A,B (commands/cell_placement.py)

    def run(args):
        import json
        from pathlib import Path

        if args.scene is not None:  # a cell other than the paper's: its robots' mounts
            from kinematics.scene_file import load_cell

            from .cell_placement import run_cell

            cf = load_cell(args.scene, range_check=args.range_check)
            if cf.scene is None:
                return run_cell(args, cf)

        import numpy as np

        from coverings.placement import (
            PlacementChecker,
            load_map,
            obstacle_distances,
            placement_areas,
            render_map_png,
            save_map,
        )
        from coverings.placement_proof import prover_for
        from coverings.store import load_layers
        from kinematics.params import DEG, MM, ConfigError

        from .cli import _load

        scene = _load(args)
        layers, problems = load_layers(scene, args.layers)
        need = ["serial_area", "tripod_area_swept" if args.swept else "tripod_area"]
        bad = {n: problems[n] for n in need if n in problems}
        if bad:
            raise ConfigError("cannot use the layers: " + "; ".join(bad.values())
                              + " — run `multirobot covering` first")  # fmt: skip
        which = "certain" if args.certain else "possible"
        criterion = args.criterion or ("paper" if args.map else "certified")
        if criterion == "certified" and args.certain:
            raise ConfigError("--criterion certified: proofs use the possible areas; "
                              "--certain takes --criterion paper")  # fmt: skip
        if args.refine and criterion != "certified":
            raise ConfigError("--refine: only with --criterion certified")
        if criterion == "certified" and args.map and args.swept:
            raise ConfigError("--map --criterion certified: at the scene pose's tilt only "
                              "(not --swept)")  # fmt: skip
        if args.refine and args.swept:
            raise ConfigError("--refine: at one tilt only (the covering's boxes at the pose's "
                              "φ), not --swept")  # fmt: skip
        tri, ser = placement_areas(scene, layers, swept=args.swept, which=which)
        checker = PlacementChecker(scene, tri, ser, diagonal=args.diagonal)
        out: dict = {"scene": scene.name, "tripod_area": "swept" if args.swept else
                     f"at phi = {scene.pose.phi / DEG:g} deg", "voxels": which,
                     "threshold_mm": checker.threshold / MM}  # fmt: skip
        verdicts = []
        if args.map:
            pr = scene.placement_ranges
            xr = args.x_range_mm or (pr.x_range[0] / MM, pr.x_range[1] / MM, 50.0)
            yr = args.y_range_mm or (pr.y_range[0] / MM, pr.y_range[1] / MM, 50.0)
            lams_deg = args.lambdas_deg or list(range(0, 360, 45))
            n = len(lams_deg)
            for opt, (lo, hi, step) in (("--x-range-mm", xr), ("--y-range-mm", yr)):
                if not (lo <= hi and step > 0):
                    raise ConfigError(f"{opt} {lo:g} {hi:g} {step:g}: need MIN <= MAX and "
                                      "STEP > 0 mm")  # fmt: skip
                n *= int((hi - lo) // step) + 1
            if n > MAX_MAP_PLACEMENTS:
                raise ConfigError(f"--x-range-mm, --y-range-mm, --lambdas-deg: {n:.3g} "
                                  f"placements; allowed: at most {MAX_MAP_PLACEMENTS:.0e} "
                                  "(take larger steps)")  # fmt: skip
            xs = np.arange(xr[0], xr[1] + 1e-9, xr[2]) * MM
            ys = np.arange(yr[0], yr[1] + 1e-9, yr[2]) * MM
            lams = np.array(lams_deg, dtype=float) * DEG
            outdir = Path(args.out)
            if criterion == "certified":
                from .proof_map import run_proof_map

                out["criterion"] = criterion
                out["map"] = run_proof_map(scene, layers, xs, ys, lams, outdir,
                                           refine=args.refine, quiet=args.quiet)  # fmt: skip
                verdicts.append(out["map"]["undecided"] == out["map"]["proven_intersect"] == 0)
            else:
                bar = TqdmProgress("placement map", disable=args.quiet)
                try:
                    dist = checker.map(xs, ys, lams, progress=bar)
                finally:
                    bar.close()
                outdir.mkdir(parents=True, exist_ok=True)
                npz = outdir / f"placement_map_{scene.name}.npz"
                save_map(npz, scene, xs, ys, lams, dist, checker.threshold,
                         tripod_area=out["tripod_area"], voxels=which)  # fmt: skip
                data = load_map(npz)
                counts = {k: int((data["verdict"] == c).sum()) for c, k in enumerate(
                    ("intersect", "possible", "safe"))}  # fmt: skip
                out["map"] = {"file": str(npz), "placements": int(dist.size), **counts}
                try:
                    png = outdir / f"placement_map_{scene.name}.png"
                    render_map_png(png, data)
                    out["map"]["png"] = str(png)
                except RuntimeError as exc:
                    out["map"]["png"] = f"not written: {exc}"
        else:
            if args.x_mm is not None or args.y_mm is not None or args.lambda_deg is not None:
                if None in (args.x_mm, args.y_mm, args.lambda_deg):
                    raise ConfigError("give all of --x-mm, --y-mm, --lambda-deg")
                cases = [("given", args.x_mm * MM, args.y_mm * MM, args.lambda_deg * DEG, "",
                          scene.pose.phi)]  # fmt: skip
                if args.range_check:
                    given = scene.pose.replace(x_s=cases[0][1], y_s=cases[0][2], lam=cases[0][3])
                    scene.check_pose(given, names={"x_s": "--x-mm", "y_s": "--y-mm",
                                                   "lam": "--lambda-deg"})  # fmt: skip
            else:
                names = args.pose or [p.name for p in scene.poses if p.expect in
                                      ("safe", "possible", "intersect")]  # fmt: skip
                cases = []
                for nm in names:
                    try:
                        c = scene.pose_named(nm)
                    except KeyError as exc:
                        raise ConfigError(str(exc.args[0])) from None
                    exp = next(p.expect for p in scene.poses if p.name == nm)
                    cases.append((nm, c.x_s, c.y_s, c.lam, exp, c.phi))
            out["placements"] = []
            out["criterion"] = criterion
            provers: dict = {}  # by tilt: a named pose is proven at its own φ
            for nm, x, y, lam, exp, phi in cases:
                r = checker.check(x, y, lam)
                paper = {"distance_mm": r.distance / MM, "verdict": r.verdict,
                         "ms": r.seconds * 1e3,
                         "closest_voxels_mm": (r.closest / MM).round(3).tolist()}  # fmt: skip
                entry = {"name": nm, "x_mm": x / MM, "y_mm": y / MM, "lambda_deg": lam / DEG,
                         "expected": exp or None}  # fmt: skip
                if criterion == "paper":
                    verdicts.append(r.verdict == "safe")
                    entry.update(paper)
                else:
                    key = None if args.swept else phi
                    if key not in provers:
                        provers[key] = prover_for(scene, layers, swept=args.swept, phi=phi)
                    proof = provers[key].prove(x, y, lam, refine=args.refine).as_dict()
                    proof["phi_deg"] = None if args.swept else phi / DEG
                    verdicts.append(proof["verdict"] == "proven_safe")
                    entry.update(verdict=proof["verdict"], ms=proof["seconds"] * 1e3,
                                 evidence=proof, paper=paper)  # fmt: skip
                out["placements"].append(entry)
                if scene.obstacles:
                    sv = checker.serial_voxels(x, y, lam)
                    out["placements"][-1]["serial_obstacles"] = [
                        {**o, "distance_mm": o["distance"] / MM}
                        for o in obstacle_distances(sv, scene.obstacles)
                    ]
        if scene.obstacles:
            out["tripod_obstacles"] = [
                {"obstacle": o["obstacle"], "distance_mm": o["distance"] / MM}
                for o in obstacle_distances(tri, scene.obstacles)
            ]
        if args.json:
            print(json.dumps(out, indent=2, ensure_ascii=False, default=float))  # noqa: T201
        else:
            lines = [f"scene {scene.name}: tripod area {out['tripod_area']}, {which} voxels, "
                     f"threshold D_link + k·δ = {out['threshold_mm']:.2f} mm"]  # fmt: skip
            for c in out.get("placements", []):
                exp = f"  (paper: {c['expected']})" if c["expected"] else ""
                head = f"  {c['name']:<40} x={c['x_mm']:g} y={c['y_mm']:g} λ={c['lambda_deg']:g}: "
                if "evidence" in c:
                    lines.append(head + f"{_proof_text(c['evidence'])}; condition (56): Δ = "
                                 f"{c['paper']['distance_mm']:.1f} mm -> {c['paper']['verdict']}"
                                 f"{exp} [{c['ms']:.1f} ms]")  # fmt: skip
                else:
                    lines.append(head + f"Δ = {c['distance_mm']:.1f} mm -> {c['verdict']}{exp} "
                                 f"[{c['ms']:.1f} ms]")  # fmt: skip
            if "map" in out and out.get("criterion") == "certified":
                m = out["map"]
                lines.append(
                    f"  proven map: {m['placements']} placements — proven_safe "
                    f"{m['proven_safe']}, proven_intersect {m['proven_intersect']}, "
                    f"undecided {m['undecided']} ({m['undecided_percent']:.2f} %) in "
                    f"{m['seconds']:.1f} s ({m['placements_per_s']:.0f} placements/s)"
                )
                lines.append(f"  wrote {m['file']} and {m['png']}")
            elif "map" in out:
                m = out["map"]
                lines.append(f"  map: {m['placements']} placements — safe {m['safe']}, possible "
                             f"{m['possible']}, intersect {m['intersect']}")  # fmt: skip
                lines.append(f"  wrote {m['file']} and {m['png']}")
            for o in out.get("tripod_obstacles", []):
                lines.append(f"  tripod area to {o['obstacle']}: {o['distance_mm']:.1f} mm")
            print("\n".join(lines))  # noqa: T201
        return 0 if all(verdicts) else 1

    p.set_defaults(func=run)


def _proof_text(ev: dict) -> str:
    """One line for a certified verdict and its evidence (``PlacementProof.as_dict()``)."""
    bound = f"lower bound {ev['lower_bound_mm']:.1f} mm vs radii {ev['radii_sum_mm']:.1f} mm"
    if ev["verdict"] == "proven_safe":
        return f"proven_safe ({bound})"
    if ev["verdict"] == "proven_intersect":
        w = ev["witness"] or {}
        links = " and ".join(str(n) for n in w.get("links", ())) or "links"
        return f"proven_intersect (witness: {links} intersect; {bound})"
    return f"undecided (gap {ev['gap_mm']:.1f} mm; {bound}; {ev.get('refine', '')})"


REGISTRARS = [_view, _covering, _placement, _reproduce, _trajectory]
