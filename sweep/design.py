"""Design points of a sweep: the full grid, uniform random, or scrambled Sobol (seeded).

A point is a dict {scene key: value in the key's unit}; its key is the sha256 of the
canonical JSON of that dict (values as exact float reprs), so a rerun finds the points
already computed whatever the order or the batching.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
from dataclasses import dataclass

import numpy as np

from .spec import SweepSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Point:
    """One design point: its position in the design, parameter hash and values."""

    index: int
    key: str
    params: dict[str, float]


def point_key(params: dict[str, float]) -> str:
    """sha256 (16 hex digits) of the point's parameters (order-independent, exact)."""
    text = json.dumps({k: float(v).hex() for k, v in sorted(params.items())})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def unit_samples(spec: SweepSpec) -> np.ndarray:
    """(n, d) samples of [0, 1)^d for a random or Sobol design (d = number of parameters)."""
    d = len(spec.parameters)
    assert spec.n is not None and spec.seed is not None
    if spec.design == "random":
        return np.random.default_rng(spec.seed).random((spec.n, d))
    if spec.design == "sobol":
        from scipy.stats import qmc

        sob = qmc.Sobol(d, scramble=True, seed=np.random.default_rng(spec.seed))
        if spec.n & (spec.n - 1):
            log.info("Sobol design of %d points: a power of 2 keeps its balance", spec.n)
        return sob.random(spec.n)
    raise ValueError(f"not a sampled design: {spec.design!r}")


def design_values(spec: SweepSpec) -> np.ndarray:
    """(n, d) parameter values of every design point, in the keys' units."""
    if spec.design == "grid":
        axes = [p.grid_values() for p in spec.parameters]
        return np.array(list(itertools.product(*axes)), dtype=np.float64).reshape(-1, len(axes))
    u = unit_samples(spec)
    return np.stack([p.from_unit(u[:, j]) for j, p in enumerate(spec.parameters)], axis=1)


def design_points(spec: SweepSpec) -> list[Point]:
    """Every design point of the spec (grid: last parameter fastest). Points with equal
    values (a value list under random sampling) appear once."""
    vals = design_values(spec)
    keys = spec.keys
    out: list[Point] = []
    seen: set[str] = set()
    for i, row in enumerate(vals):
        params = {k: float(v) for k, v in zip(keys, row)}
        h = point_key(params)
        if h in seen:
            continue
        seen.add(h)
        out.append(Point(i, h, params))
    return out
