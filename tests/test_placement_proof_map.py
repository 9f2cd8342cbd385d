"""coverings.placement_refine (--refine) and coverings.placement_proof_map (the proven map):
interval enclosures against sampled configurations, refined verdicts against an independent
sampler of feasible configuration pairs, the map against single verdicts, the npz file, the
command line's exit codes."""

from __future__ import annotations

import dataclasses
import io
import json
import math

import numpy as np
import pytest

from coverings.npz_file import CoveringFileError
from coverings.placement_proof import (
    PROOF_VERDICTS,
    PROVEN_INTERSECT,
    PROVEN_SAFE,
    UNDECIDED,
    prover_for,
)
from coverings.placement_proof_map import CODES, ProofMap, load_proof_map, save_proof_map
from coverings.placement_refine import enclose
from coverings.store import load_layers
from coverings.tripod_constraints import TripodConstraints, point_feasible
from kinematics.config import load_scene
from kinematics.interference import check_batch, link_segments
from kinematics.model import CellModel
from kinematics.params import DEG, MM
from kinematics.tripod import frame1_transform
from tests.test_placement_proof import _axis_distances, _own_feasible_pairs
from tests.test_store import members, npy, rezip

#: placements the voxel bound leaves undecided on the shipped layers (found by the map)
UNDECIDED_BY_VOXELS = [(0.1, -0.45, 270 * DEG), (-0.9, 0.25, 45 * DEG), (-0.6, 0.15, 90 * DEG)]


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def prover(scene):
    layers, problems = load_layers(scene, names=["tripod_area", "serial_area"])
    assert not problems, problems
    return prover_for(scene, layers, n_tripod=4000, n_serial=4000)


def test_enclosures_hold_sampled_link_points(scene):
    """Every end point of the 7 moving links, for random configurations inside random boxes,
    lies in the box's interval enclosure (frame 1)."""
    rng = np.random.default_rng(3)
    tp = scene.tripod
    lo0 = np.array([tp.z_range[0], tp.psi_range[0], tp.theta_range[0]])
    hi0 = np.array([tp.z_range[1], tp.psi_range[1], tp.theta_range[1]])
    model = CellModel.from_scene(scene, pairs="tripod")
    rot, t = frame1_transform(0.3, tp.base_offset_x, tp.base_offset_y)
    # link order of kinematics.model: leg1-3, platform12, 23, 31, base (3), tool
    rows = [0, 1, 2, 3, 4, 5, 9]
    for _ in range(30):
        a = lo0 + (hi0 - lo0) * rng.random(3)
        w = (hi0 - lo0) * rng.random(3) * 0.2
        lo, hi = a, np.minimum(a + w, hi0)
        enc = enclose(scene, lo[None], hi[None])[0]  # (7, 2, 2, 3)
        x = lo + (hi - lo) * rng.random((200, 3))
        q = np.zeros((200, 10))
        q[:, :3], q[:, 3] = x, 0.3
        seg = link_segments(model, q)[:, rows]  # (200, 7, 2, 3) frame 0
        seg1 = (seg - t) @ rot  # frame 1
        tol = 1e-9
        assert (seg1 >= enc[None, :, :, 0] - tol).all()
        assert (seg1 <= enc[None, :, :, 1] + tol).all()


def _check_witness(scene, proof, pl):
    w = proof.witness
    t, s = w["tripod"], w["serial"]
    x = np.array([[t["z_mm"] * MM, t["psi_deg"] * DEG, t["theta_deg"] * DEG]])
    assert point_feasible(TripodConstraints(scene.tripod, det_sign=scene.tripod.det_sign), x)[0]
    q = np.zeros((1, 10))
    q[0, :3], q[0, 3] = x[0], t["phi_deg"] * DEG
    q[0, 4:7] = [s[f"theta{i}_deg"] * DEG for i in (1, 2, 3)]
    q[0, 7:] = pl
    assert not check_batch(CellModel.from_scene(scene, pairs="tripod"), q).collide[0]
    jl, jh = np.array(scene.serial.joint_min), np.array(scene.serial.joint_max)
    assert ((q[0, 4:7] >= jl) & (q[0, 4:7] <= jh)).all()
    assert _axis_distances(scene, q[:, :7], pl)[0] <= proof.radii  # capsules meet


def test_refined_verdicts_are_sound(scene, prover):
    """Placements the voxel bound leaves undecided, refined: a proven_safe one has no
    sampled feasible configuration pair with capsules in contact (axis distance ≤ radii
    sum; 20 000 pairs) and none below the refined bound; a proven_intersect one's witness
    is re-checked here; an undecided one reports the refinement and its gap."""
    rng = np.random.default_rng(11)
    q7 = _own_feasible_pairs(scene, 20_000, rng, scene.pose.phi)
    seen = set()
    for pl in UNDECIDED_BY_VOXELS:
        assert prover.lower_bound(*pl)[0] <= prover.radii  # the voxel bound does not decide
        # the box budget decides, not the clock (the machine may be loaded)
        proof = prover.prove(*pl, refine=True, budget={"max_seconds": 600.0})
        seen.add(proof.verdict)
        d = _axis_distances(scene, q7, pl)
        assert (d >= proof.lower_bound).all()
        if proof.verdict == PROVEN_SAFE:
            assert proof.lower_bound > proof.radii and (d > proof.radii).all()
            assert proof.stats["refine"]["settled"]
        elif proof.verdict == PROVEN_INTERSECT:
            _check_witness(scene, proof, pl)
        else:
            ev = proof.as_dict()
            assert ev["refinement"]["stopped"] and ev["gap_mm"] > 0
    assert PROVEN_SAFE in seen, seen  # refinement settles at least one of them


def test_undecided_says_the_gap_and_refine(prover):
    pl = UNDECIDED_BY_VOXELS[0]
    proof = prover.prove(*pl, search=False)
    assert proof.verdict == UNDECIDED
    msg = proof.as_dict()["refine"]
    assert "--refine" in msg and f"{proof.gap * 1e3:.1f} mm" in msg


@pytest.fixture(scope="module")
def small_map(prover):
    xs = np.arange(-0.7, 0.31, 0.1)
    ys = np.arange(-0.7, 0.31, 0.1)
    lams = np.array([0.0, 135 * DEG])
    return ProofMap(prover).map(xs, ys, lams)


def test_map_counts_add_up_and_match_single_verdicts(prover, small_map):
    m = small_map
    assert sum(m["counts"].values()) == m["verdict"].size
    assert all(m["counts"][v] > 0 for v in (PROVEN_SAFE, PROVEN_INTERSECT))
    rng = np.random.default_rng(2)
    cells = np.argwhere(np.ones(m["verdict"].shape, dtype=bool))
    for a, i, j in cells[rng.choice(len(cells), 25, replace=False)]:
        pl = (m["x"][i], m["y"][j], m["lam"][a])
        single = prover.prove(*pl)
        got = next(v for v, c in CODES.items() if c == m["verdict"][a, i, j])
        assert got in PROOF_VERDICTS
        if UNDECIDED not in (got, single.verdict):
            assert got == single.verdict, (pl, got, single.verdict)
        if got == PROVEN_SAFE:
            assert m["lower_bound"][a, i, j] > prover.radii


def test_map_verdicts_are_sound(scene, prover, small_map):
    """Independent sampler on the map's cells: proven_safe cells have no sampled pair in
    contact, proven_intersect cells have one pair ... (checked on the cells' own witnesses
    by single verdicts: the map re-checks each witness exactly)."""
    rng = np.random.default_rng(4)
    q7 = _own_feasible_pairs(scene, 4_000, rng, scene.pose.phi)
    m = small_map
    for a, i, j in np.argwhere(m["verdict"] == CODES[PROVEN_SAFE])[::7]:
        pl = (m["x"][i], m["y"][j], m["lam"][a])
        d = _axis_distances(scene, q7, pl)
        assert (d > prover.radii).all() and (d >= m["lower_bound"][a, i, j]).all()


def test_map_npz_round_trip_and_tamper_refused(scene, prover, small_map, tmp_path):
    path = tmp_path / "m.npz"
    save_proof_map(path, scene, small_map, prover.radii)
    back = load_proof_map(path, scene)
    assert np.array_equal(back["verdict"], small_map["verdict"])
    mem = members(path.read_bytes())  # one verdict edited: the content hash refuses it
    ver = np.load(io.BytesIO(mem["verdict.npy"]))
    ver.flat[0] = CODES[PROVEN_SAFE] if ver.flat[0] != CODES[PROVEN_SAFE] else 0
    mem["verdict.npy"] = npy(ver)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(rezip(mem))
    with pytest.raises(CoveringFileError, match="edited or damaged"):
        load_proof_map(bad, scene)
    with pytest.raises(CoveringFileError, match="stale"):  # other parameters
        load_proof_map(
            path,
            dataclasses.replace(
                scene, name="other", serial=dataclasses.replace(scene.serial, link_diameter=0.05)
            ),
        )
    with pytest.raises(CoveringFileError, match="stale .* tilt"):  # the map holds at its φ only
        tilted = dataclasses.replace(scene.pose, phi=scene.pose.phi + 0.3)
        load_proof_map(path, dataclasses.replace(scene, pose=tilted))
    # a consistent file whose safe cell has a bound at the radii is refused as damaged
    forged = dict(small_map)
    lb = small_map["lower_bound"].copy()
    lb[small_map["verdict"] == CODES[PROVEN_SAFE]] = 0.0
    forged["lower_bound"] = lb
    save_proof_map(tmp_path / "f.npz", scene, forged, prover.radii)
    with pytest.raises(CoveringFileError, match="proven_safe"):
        load_proof_map(tmp_path / "f.npz", scene)


def _run(capsys, *argv):
    from commands.cli import main

    rc = main(["placement", "--json", "--quiet", *argv])
    out = capsys.readouterr().out
    return rc, (json.loads(out) if out.strip() else None)


def test_cli_proven_map_exit_codes(capsys, tmp_path):
    out = str(tmp_path)
    far = ("--x-range-mm", "900", "1000", "100", "--y-range-mm", "900", "1000", "100",
           "--lambdas-deg", "0")  # fmt: skip
    rc, res = _run(capsys, "--map", "--criterion", "certified", "--out", out, *far)
    assert rc == 0 and res["map"]["proven_safe"] == res["map"]["placements"] == 4
    near = ("--x-range-mm", "-300", "-100", "100", "--y-range-mm", "-200", "-100", "100",
            "--lambdas-deg", "45")  # fmt: skip
    rc, res = _run(capsys, "--map", "--criterion", "certified", "--out", out, *near)
    m = res["map"]
    assert rc == 1 and m["proven_intersect"] > 0
    assert m["proven_safe"] + m["proven_intersect"] + m["undecided"] == m["placements"]
    assert load_proof_map(m["file"])["verdict"].size == m["placements"]
    rc, res = _run(capsys, "--map", "--out", out, *near)  # the paper criterion's map
    assert rc == 0 and sum(res["map"][k] for k in ("safe", "possible", "intersect")) == 6
    assert _run(capsys, "--refine", "--criterion", "paper")[0] == 2
    assert _run(capsys, "--map", "--criterion", "certified", "--swept", "--out", out)[0] == 2
    assert _run(capsys, "--refine", "--swept")[0] == 2
    assert _run(capsys, "--map", "--criterion", "certified", "--out", out,
                "--x-range-mm", "0", "100", "0")[0] == 2  # fmt: skip


def test_cli_refine_single_placement(capsys):
    x, y, lam = UNDECIDED_BY_VOXELS[0][0], UNDECIDED_BY_VOXELS[0][1], -90 * DEG  # = 270°
    args = ("--x-mm", f"{x / MM:g}", "--y-mm", f"{y / MM:g}", "--lambda-deg", f"{lam / DEG:g}")
    rc, res = _run(capsys, *args, "--refine")
    ev = res["placements"][0]["evidence"]
    assert "refinement" in ev or ev["verdict"] == PROVEN_INTERSECT
    assert rc == (0 if ev["verdict"] == PROVEN_SAFE else 1)
    assert math.isfinite(ev["lower_bound_mm"])


def test_fast_single_verdicts_equal_the_prover(scene, prover):
    """ProofMap.prove (the map's bound and witness grid first) against PlacementProver.prove
    on the Fig. 13 placements and random ones: never contradictory, witnesses re-checked."""
    from tests.test_placement_proof import FIG13

    pm = ProofMap(prover)
    rng = np.random.default_rng(8)
    placements = list(FIG13.values()) + [
        (rng.uniform(-0.8, 0.4), rng.uniform(-0.8, 0.4), rng.uniform(0, 2 * math.pi))
        for _ in range(20)
    ]
    for pl in placements:
        fast, slow = pm.prove(*pl), prover.prove(*pl)
        assert {fast.verdict, slow.verdict} != {PROVEN_SAFE, PROVEN_INTERSECT}, pl
        if fast.verdict == PROVEN_SAFE:
            assert fast.lower_bound > fast.radii
        if fast.verdict == PROVEN_INTERSECT:
            _check_witness(scene, fast, pl)
    assert [pm.prove(*FIG13[k]).verdict for k in "abc"] == [
        PROVEN_SAFE, PROVEN_INTERSECT, PROVEN_INTERSECT]  # fmt: skip


def test_segment_to_squares_bound_never_exceeds_the_true_distance():
    # the squares out of reach are only known to lie beyond the radii sum: the bound is
    # capped there, never the (larger) distance to the nearest square within reach
    from scipy.spatial import cKDTree

    from coverings.placement_refine import _segment_to_squares, segment_square_distances

    rng = np.random.default_rng(5)
    delta, radii = 0.005, 0.030
    rot = np.eye(3)
    for _ in range(200):
        cs = rng.uniform(-0.1, 0.1, size=(40, 3))
        p, q = rng.uniform(-0.1, 0.1, size=(2, 3))
        tree = cKDTree(cs)
        got = _segment_to_squares(p, q, cs, tree, rot, delta, radii, math.sqrt(2) / 2 * delta)
        n = len(cs)
        true = segment_square_distances(np.tile(p, (n, 1)), np.tile(q, (n, 1)), cs, rot, delta)
        assert got <= true.min()
        assert got <= radii + 1e-9
