"""``multirobot optimize placement``: the placement (x_s, y_s, λ) of the serial arm relative
to the tripod that satisfies the constraints and optimises an objective.

Constraints of a placement (each evaluated by :mod:`sweep.tasks`, i.e. by the existing
checks):

* the technological areas for the given poses (default: the scene's current pose) are
  ``safe`` (eq. 56; or, with ``require="possible"``, at least do not intersect);
* every given trajectory is collision-free (certified check, the trajectory moved to the
  placement);
* with a work zone: both robots certainly reach a voxel of it (certain shared reach > 0).

Objectives: ``shared-reach`` (maximise the certain shared-reach voxels, in the zone if
given; ties broken by the possible ones), ``footprint`` (minimise the xy bounding
rectangle of both technological areas), ``distance`` (minimise Δ between the areas: the
most compact placement that still meets the constraints).

Search: a coarse grid over the ranges, evaluated on Dask like a sweep; then from the best
``seeds`` feasible points a pattern search on the lattice of the final steps — the 26
neighbours at the current step, moving while one is better, the step halved down to the
final one — ending with an exhaustive search of the (2r+1)³ lattice neighbourhood of the
incumbent, repeated until the incumbent is the best of its neighbourhood. The reported
optimum is therefore at least as good as every lattice point within r final steps of it.
"""

from __future__ import annotations

import itertools
import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from .design import Point, point_key
from .run import Executor, RunStats, evaluate_points
from .spec import CURRENT, SpecError, SweepSpec, spec_from_dict

log = logging.getLogger(__name__)

OBJECTIVES = ("shared-reach", "footprint", "distance")
KEYS = ("placement.x_mm", "placement.y_mm", "placement.lambda_deg")
UNITS = ("mm", "mm", "deg")


@dataclass(frozen=True)
class Axis:
    """One placement coordinate: range [lo, hi], coarse and final steps (edge units)."""

    name: str
    lo: float
    hi: float
    coarse: float
    final: float
    unit: str

    def __post_init__(self) -> None:
        u = self.unit
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or not self.lo <= self.hi:
            raise SpecError(
                f"{self.name}: range [{self.lo:g}, {self.hi:g}] {u} must have finite min <= max"
            )
        for what, s in (("step", self.coarse), ("final step", self.final)):
            if not (math.isfinite(s) and s > 0):
                raise SpecError(f"{self.name}: {what} = {s:g} {u} must be > 0 {u}")
        m = self.coarse / self.final
        if abs(m - round(m)) > 1e-9 or round(m) < 1:
            raise SpecError(
                f"{self.name}: step {self.coarse:g} {u} must be a whole multiple "
                f"of the final step {self.final:g} {u}"
            )

    @property
    def n_final(self) -> int:
        """Number of final-lattice intervals in the range (positions 0..n_final)."""
        return int(math.floor((self.hi - self.lo) / self.final + 1e-9))

    @property
    def ratio(self) -> int:
        return int(round(self.coarse / self.final))

    def value(self, i: int) -> float:
        return float(round(self.lo + i * self.final, 9))


@dataclass(frozen=True)
class Problem:
    scene: str | None  # scene file (None: the paper's)
    axes: tuple[Axis, Axis, Axis]
    objective: str = "shared-reach"
    require: str = "safe"  # "safe" | "possible" (not intersecting)
    poses: tuple[str, ...] = (CURRENT,)
    trajectories: tuple[str, ...] = ()
    reach: str = "swept"
    zone_mm: tuple[float, ...] | None = None
    tripod_area: str = "pose"
    diagonal: str = "paper"
    seeds: int = 3
    radius: int = 2

    def __post_init__(self) -> None:
        if self.objective not in OBJECTIVES:
            raise SpecError(f"--objective {self.objective!r}: must be one of {list(OBJECTIVES)}")
        if self.require not in ("safe", "possible"):
            raise SpecError(f"--require {self.require!r}: must be 'safe' or 'possible'")
        if not 1 <= self.seeds <= 100:
            raise SpecError(f"--seeds = {self.seeds}: must be an integer in [1, 100]")
        if not 1 <= self.radius <= 5:
            raise SpecError(f"--radius = {self.radius}: must be an integer in [1, 5]")

    def spec(self) -> SweepSpec:
        """The sweep spec whose outputs evaluate a placement (its design: the coarse grid)."""
        params = {}
        for key, ax in zip(KEYS, self.axes):
            vals = [ax.value(i) for i in range(0, ax.n_final + 1, ax.ratio)]
            params[key] = {"values": vals}
        outputs: dict[str, Any] = {
            "shared_reach": self.reach,
            "trajectories": list(self.trajectories),
            "placement": {
                "tripod_area": self.tripod_area,
                "diagonal": self.diagonal,
                "sets": {"required": list(self.poses)},
            },
        }
        if self.zone_mm is not None:
            outputs["reach_zone_mm"] = list(self.zone_mm)
        data: dict[str, Any] = {
            "name": "optimize_placement",
            "parameters": params,
            "outputs": outputs,
        }
        if self.scene is not None:
            data["scene"] = str(Path(self.scene).resolve())
        return spec_from_dict(data, source="<optimize placement>", base_dir=Path.cwd())


def feasible(problem: Problem, row: dict) -> bool:
    """Does the evaluated placement meet every constraint?"""
    if row.get("error") is not None:
        return False
    v = row["placement.required.verdict"]
    if v == "intersect" or (problem.require == "safe" and v != "safe"):
        return False
    for t in problem.trajectories:
        label = Path(t).stem
        if row[f"trajectory.{label}.collides"] or not row[f"trajectory.{label}.limits_ok"]:
            return False
    if problem.zone_mm is not None and row["shared_reach.certain_voxels"] <= 0:
        return False
    return True


def score(problem: Problem, row: dict) -> tuple[float, ...]:
    """Larger is better (compared as a tuple)."""
    if problem.objective == "shared-reach":
        return (
            float(row["shared_reach.certain_voxels"]),
            float(row["shared_reach.possible_voxels"]),
        )
    if problem.objective == "footprint":
        return (-float(row["footprint_m2"]),)
    return (-float(row["placement.required.distance_mm"]),)


Lattice = tuple[int, ...]  # (i, j, k) final-lattice indices


@dataclass
class OptimizeResult:
    problem: Problem
    best: list[dict]  # the best feasible placements (rows), best first
    evaluated: int
    coarse_points: int
    feasible_points: int
    rounds: int
    stats: RunStats
    table: dict[Lattice, dict] = field(repr=False, default_factory=dict)


class _Search:
    def __init__(self, problem: Problem, ex: Executor):
        self.p = problem
        self.ex = ex
        self.spec = problem.spec()
        self.rows: dict[Lattice, dict] = {}
        self.stats = RunStats()

    def params(self, ijk: Lattice) -> dict[str, float]:
        return {k: ax.value(i) for k, ax, i in zip(KEYS, self.p.axes, ijk)}

    def inside(self, ijk: Lattice) -> bool:
        return all(0 <= i <= ax.n_final for i, ax in zip(ijk, self.p.axes))

    def evaluate(self, cells) -> None:
        todo = sorted({c for c in cells if self.inside(c) and c not in self.rows})
        if not todo:
            return
        pts = []
        by_key = {}
        for n, c in enumerate(todo):
            prm = self.params(c)
            k = point_key(prm)
            by_key[k] = c
            pts.append(Point(len(self.rows) + n, k, prm))

        def sink(rows):
            for r in rows:
                self.rows[by_key[r["key"]]] = r

        evaluate_points(self.ex, self.spec, pts, sink, stats=self.stats)

    def good(self, c: Lattice) -> bool:
        return c in self.rows and feasible(self.p, self.rows[c])

    def value(self, c: Lattice):
        return score(self.p, self.rows[c])

    def better(self, a: Lattice, b: Lattice) -> bool:
        """a strictly better than b (ties: the smaller lattice index, for determinism)."""
        va, vb = self.value(a), self.value(b)
        return va > vb or (va == vb and a < b)


def optimize_placement(problem: Problem, ex: Executor) -> OptimizeResult:
    """Coarse sweep then local refinement (see the module docstring)."""
    s = _Search(problem, ex)
    axes = problem.axes
    coarse = list(itertools.product(*(range(0, ax.n_final + 1, ax.ratio) for ax in axes)))
    s.evaluate(coarse)
    n_coarse = len(s.rows)
    good = [c for c in coarse if s.good(c)]
    if not good:
        return OptimizeResult(problem, [], len(s.rows), n_coarse, 0, 0, s.stats, s.rows)
    good.sort(key=lambda c: (s.value(c), tuple(-i for i in c)), reverse=True)
    incumbents = list(dict.fromkeys(good[: problem.seeds]))
    rounds = 0
    # pattern search: 26 neighbours at the current step, halving down to the final lattice
    step = [ax.ratio for ax in axes]
    while True:
        moved = True
        while moved:
            rounds += 1
            cand = {}
            for c in incumbents:
                cand[c] = [
                    tuple(c[k] + d[k] * step[k] for k in range(3))
                    for d in itertools.product((-1, 0, 1), repeat=3)
                    if any(d)
                ]
            s.evaluate(x for v in cand.values() for x in v)
            moved = False
            new = []
            for c in incumbents:
                best = c
                for x in cand[c]:
                    if s.good(x) and s.better(x, best):
                        best = x
                moved |= best != c
                new.append(best)
            incumbents = list(dict.fromkeys(new))
        if all(v == 1 for v in step):
            break
        step = [max(1, v // 2) for v in step]
    # exhaustive neighbourhood of radius r on the final lattice, until nothing is better
    r = problem.radius
    offsets = [d for d in itertools.product(range(-r, r + 1), repeat=3) if any(d)]
    while True:
        rounds += 1
        s.evaluate(tuple(c[k] + d[k] for k in range(3)) for c in incumbents for d in offsets)
        new = []
        for c in incumbents:
            best = c
            for d in offsets:
                x = (c[0] + d[0], c[1] + d[1], c[2] + d[2])
                if s.good(x) and s.better(x, best):
                    best = x
            new.append(best)
        if new == incumbents:
            break
        incumbents = list(dict.fromkeys(new))
    ranked = sorted(set(incumbents), key=lambda c: (s.value(c), tuple(-i for i in c)), reverse=True)
    n_good = sum(s.good(c) for c in s.rows)
    return OptimizeResult(
        problem, [s.rows[c] for c in ranked], len(s.rows), n_coarse, n_good, rounds, s.stats, s.rows
    )


# ------------------------------------------------------------------------------ scene file


def set_scene_keys(text: str, values: dict[str, float]) -> str:
    """The scene file ``text`` with ``table.key = value`` set (comments and layout kept;
    a missing key is added at the top of its table, a missing table at the end)."""
    lines = text.splitlines()
    todo = dict(values)
    table = ""
    header = re.compile(r"^\s*\[([A-Za-z0-9_.]+)\]\s*(#.*)?$")
    first_line: dict[str, int] = {}
    for n, line in enumerate(lines):
        m = header.match(line)
        if m:
            table = m.group(1)
            first_line.setdefault(table, n)
            continue
        if line.lstrip().startswith("[["):
            table = "[[array]]"
            continue
        for full in list(todo):
            t, key = full.split(".", 1)
            if t != table:
                continue
            km = re.match(rf"^(\s*{re.escape(key)}\s*=\s*)([^#]*?)(\s*#.*)?$", line)
            if km:
                lines[n] = f"{km.group(1)}{_num(todo.pop(full))}{km.group(3) or ''}"
    inserts: dict[int, list[str]] = {}
    tail: list[str] = []
    for full, v in todo.items():
        t, key = full.split(".", 1)
        if t in first_line:
            inserts.setdefault(first_line[t], []).append(f"{key} = {_num(v)}")
        else:
            tail += ["", f"[{t}]", f"{key} = {_num(v)}"]
    out: list[str] = []
    for n, line in enumerate(lines):
        out.append(line)
        out.extend(inserts.get(n, []))
    return "\n".join(out + tail) + "\n"


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def write_best_scene(problem: Problem, row: dict, path: str | Path) -> Path:
    """Write the scene file with the best placement in [placement] (checked by reading it
    back)."""
    from kinematics.config import DEFAULT_SCENE, load_scene

    src = Path(problem.scene) if problem.scene else DEFAULT_SCENE
    values = {k: row[k] for k in KEYS}
    text = src.read_text(encoding="utf-8")
    data = tomllib.loads(text)
    if data.get("schema_version") == 2:  # [pose] <arm>.x_mm etc. (kinematics.scene_file)
        arm = data["robots"][1]["name"]
        text = set_scene_keys(text, {f"pose.{arm}.{k.split('.')[1]}": v for k, v in values.items()})
    else:
        text = set_scene_keys(text, values)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    sc = load_scene(path)
    got = (sc.pose.x_s * 1e3, sc.pose.y_s * 1e3, math.degrees(sc.pose.lam))
    if not np.allclose(got, [values[k] for k in KEYS], atol=1e-9):
        raise RuntimeError(f"{path}: the written placement reads back as {got}")
    return path
