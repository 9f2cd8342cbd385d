"""``multirobot placement --map --criterion certified [--refine]``: the proven placement map
(:mod:`coverings.placement_proof_map`) -> npz, PNG and a summary dict."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from coverings.placement_proof import PROVEN_INTERSECT, PROVEN_SAFE, UNDECIDED, prover_for
from coverings.placement_proof_map import (
    ProofMap,
    load_proof_map,
    render_proof_map_png,
    save_proof_map,
)
from kinematics.params import Scene

from .subcommands import TqdmProgress


def run_proof_map(scene: Scene, layers: dict, xs: np.ndarray, ys: np.ndarray,
                  lams: np.ndarray, outdir: Path, *, refine: bool = False,
                  quiet: bool = False) -> dict:  # fmt: skip
    """Compute, write and re-read the proven map; returns the counts, files and timings."""
    t0 = time.perf_counter()
    prover = prover_for(scene, layers)
    pm = ProofMap(prover)
    t_index = time.perf_counter() - t0
    bar = TqdmProgress("proven placement map", disable=quiet)
    try:
        m = pm.map(xs, ys, lams, refine=refine, progress=bar)
    finally:
        bar.close()
    outdir.mkdir(parents=True, exist_ok=True)
    npz = outdir / f"placement_proof_map_{scene.name}.npz"
    save_proof_map(npz, scene, m, prover.radii, refined=refine)
    data = load_proof_map(npz, scene)
    n = int(data["verdict"].size)
    c = m["counts"]
    out = {
        "file": str(npz),
        "placements": n,
        PROVEN_SAFE: c[PROVEN_SAFE],
        PROVEN_INTERSECT: c[PROVEN_INTERSECT],
        UNDECIDED: c[UNDECIDED],
        "undecided_percent": 100.0 * c[UNDECIDED] / max(n, 1),
        "refine": refine,
        "index_seconds": t_index,
        "seconds": m["seconds"],
        "placements_per_s": n / max(m["seconds"], 1e-12),
        "exact_bounds": m["exact_bounds"],
        "refined_cells": m["refined"],
    }
    try:
        png = outdir / f"placement_proof_map_{scene.name}.png"
        render_proof_map_png(png, data)
        out["png"] = str(png)
    except RuntimeError as exc:
        out["png"] = f"not written: {exc}"
    return out
