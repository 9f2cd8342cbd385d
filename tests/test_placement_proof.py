"""coverings.placement_proof: exact cube-square distances against dense sampling, the certified
lower bound against sampled feasible configurations of both robots, witnesses re-checked
with the kinematics functions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import cdist
from scipy.spatial.transform import Rotation

from coverings.placement_proof import (
    PROOF_VERDICTS,
    PROVEN_INTERSECT,
    PROVEN_SAFE,
    PlacementProver,
    cube_square_distances,
    prover_for,
)
from coverings.store import load_layers
from coverings.tripod_constraints import TripodConstraints, point_feasible
from kinematics.config import load_scene
from kinematics.interference import check_batch, link_segments
from kinematics.model import CellModel
from kinematics.params import DEG, MM
from kinematics.segments import segment_distances

FIG13 = {"a": (-300 * MM, -200 * MM, 150 * DEG), "b": (-200 * MM, -200 * MM, 100 * DEG),
         "c": (-100 * MM, -100 * MM, 45 * DEG)}  # fmt: skip


def _grid(n):
    g = np.linspace(-0.5, 0.5, n)
    return g


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 3.0))
def test_cube_square_distance_is_exact(seed, spread):
    rng = np.random.default_rng(seed)
    d = 0.01
    rot = Rotation.random(random_state=seed).as_matrix()
    cc = rng.normal(size=3) * d
    cs = cc + rng.normal(size=3) * d * spread
    got = cube_square_distances(cc[None], cs[None], rot, d)[0]
    g = _grid(13)
    cube = cc + np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * d
    sq = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2) * d
    square = cs + sq[:, :1] * rot[:, 0] + sq[:, 1:] * rot[:, 2]
    upper = cdist(cube, square).min()
    h = d / 12
    assert got <= upper + 1e-12  # never above a true distance of two points of the shapes
    assert got >= upper - (math.sqrt(3) + math.sqrt(2)) / 2 * h - 1e-12  # and exact to the grid


def test_cube_square_distance_known_cases():
    d = 0.01
    eye = np.eye(3)
    assert cube_square_distances([[0, 0, 0]], [[0, 0, 0]], eye, d)[0] == 0.0
    # square in x-z, moved along y by 3δ: the gap is 3δ - δ/2
    assert cube_square_distances([[0, 0, 0]], [[0, 3 * d, 0]], eye, d)[0] == pytest.approx(2.5 * d)
    # along x by 2δ: faces δ apart
    assert cube_square_distances([[0, 0, 0]], [[2 * d, 0, 0]], eye, d)[0] == pytest.approx(d)


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def prover(scene):
    layers, problems = load_layers(scene)
    assert not problems, problems
    return prover_for(scene, layers, n_tripod=4000, n_serial=4000)


def _own_feasible_pairs(scene, n, rng, phi):
    """n random pairs of feasible configurations (tripod constraints with margins and no
    tripod link intersection; serial joints in their box), as (n, 7): z, ψ, θ, φ, θ1..3."""
    tp, ss = scene.tripod, scene.serial
    cons = TripodConstraints(tp, det_sign=tp.det_sign)
    model = CellModel.from_scene(scene, pairs="tripod")
    lo = np.array([tp.z_range[0], tp.psi_range[0], tp.theta_range[0]])
    hi = np.array([tp.z_range[1], tp.psi_range[1], tp.theta_range[1]])
    out = []
    while sum(len(o) for o in out) < n:
        x = lo + (hi - lo) * rng.random((4 * n, 3))
        x = x[point_feasible(cons, x)]
        q = np.zeros((len(x), 10))
        q[:, :3], q[:, 3] = x, phi
        q = q[~check_batch(model, q).collide]
        jl, jh = np.array(ss.joint_min), np.array(ss.joint_max)
        q[:, 4:7] = jl + (jh - jl) * rng.random((len(q), 3))
        out.append(q[:, :7])
    return np.concatenate(out)[:n]


def _axis_distances(scene, q7, placement):
    q = np.zeros((len(q7), 10))
    q[:, :7] = q7
    q[:, 7:] = placement
    seg = link_segments(CellModel.from_scene(scene), q)
    d = np.full(len(q), np.inf)
    for a in range(10):
        for b in range(10, 13):
            d = np.minimum(d, segment_distances(seg[:, a, 0], seg[:, a, 1], seg[:, b, 0],
                                                seg[:, b, 1])[0])  # fmt: skip
    return d


@pytest.mark.parametrize("fig", sorted(FIG13))
def test_the_bound_holds_for_sampled_configurations_and_witnesses_are_true(scene, prover, fig):
    rng = np.random.default_rng(ord(fig))
    pl = FIG13[fig]
    proof = prover.prove(*pl)
    assert proof.verdict in PROOF_VERDICTS
    # no feasible pair of configurations has link axes closer than the certified bound
    q7 = _own_feasible_pairs(scene, 20_000, rng, scene.pose.phi)
    assert (_axis_distances(scene, q7, pl) >= proof.lower_bound).all()
    if proof.verdict == PROVEN_SAFE:
        assert proof.lower_bound > proof.radii
    if proof.verdict == PROVEN_INTERSECT:  # the witness, re-checked here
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
        assert _axis_distances(scene, q[:, :7], pl)[0] <= proof.radii


def test_random_placements_never_contradict(scene, prover):
    """A proven-safe placement has no sampled feasible pair within the radii; a witness of a
    proven intersection is below the radii (random placements around the tripod)."""
    rng = np.random.default_rng(5)
    q7 = _own_feasible_pairs(scene, 5_000, rng, scene.pose.phi)
    for _ in range(12):
        pl = (rng.uniform(-0.6, 0.2), rng.uniform(-0.6, 0.2), rng.uniform(0, 2 * math.pi))
        proof = prover.prove(*pl)
        d = _axis_distances(scene, q7, pl)
        assert (d >= proof.lower_bound).all()
        if proof.verdict == PROVEN_SAFE:
            assert (d > proof.radii).all()
        if proof.verdict == PROVEN_INTERSECT:
            assert proof.witness["axis_distance_mm"] * MM <= proof.radii


N_RANDOM_SHIFTED = 200  # random placements of the lattice test (issue 16), besides Fig. 13
N_SHIFTS = 8  # lattices: the shipped one and 7 shifted by random fractions of δ per axis


@pytest.mark.slow
def test_proven_verdicts_do_not_depend_on_the_lattice(scene, record_property):
    """Both areas recomputed on lattices shifted by random fractions of δ (N_SHIFTS, the
    first the shipped one), each built once and reused for every placement: over the three
    Fig. 13 placements and N_RANDOM_SHIFTED random ones, no proven verdict changes with the
    lattice (a placement is never proven safe on one lattice and proven to intersect on
    another; Fig. 13 keeps safe / intersect / intersect on every lattice), every bound stays
    below the axis distances of sampled feasible configurations and of the witness found.

    The witness search does not look at the lattice (it draws configurations), so it runs
    once per placement; the full verdict (:meth:`PlacementProver.prove`) runs for Fig. 13
    on every lattice, the random placements take each lattice's certified bound."""
    from coverings.serial_workspace import serial_workspace
    from coverings.workspace import certified_tripod_area, tripod_workspace

    rng = np.random.default_rng(23)
    delta = scene.covering.delta
    paving = tripod_workspace(scene, area=False, check_links=False).paving
    fig = [FIG13[k] for k in "abc"]
    placements = fig + [
        (rng.uniform(-0.5, 0.0), rng.uniform(-0.5, 0.0), rng.uniform(0, 2 * math.pi))
        for _ in range(N_RANDOM_SHIFTED)
    ]
    q7 = _own_feasible_pairs(scene, 3_000, rng, scene.pose.phi)
    d_min = np.array([_axis_distances(scene, q7, pl).min() for pl in placements])
    bounds = np.zeros((N_SHIFTS, len(placements)))
    fig_verdicts: list[list[str]] = []
    provers = []
    for k in range(N_SHIFTS):
        off_t = np.zeros(3) if k == 0 else rng.random(3) * delta
        off_s = (0.0, 0.0) if k == 0 else tuple(rng.random(2) * delta)
        tri = certified_tripod_area(scene, paving, offset=off_t)
        sw = serial_workspace(scene, offset=off_s)
        pr = PlacementProver(scene, tri, sw.area_inner | sw.area_boundary, phi=scene.pose.phi,
                             n_tripod=2000, n_serial=2000, seed=k, tripod_offset=off_t,
                             serial_offset=off_s)  # fmt: skip
        bounds[k] = [pr.lower_bound(*pl)[0] for pl in placements]
        fig_verdicts.append([pr.prove(*pl).verdict for pl in fig])
        provers.append(pr)
    assert (bounds <= d_min).all()  # no bound above a true distance, on any lattice
    radii = provers[0].radii
    assert fig_verdicts == [[PROVEN_SAFE, PROVEN_INTERSECT, PROVEN_INTERSECT]] * N_SHIFTS
    # a witness for every placement not proven safe on every lattice (found once)
    n_safe = n_intersect = n_mixed = 0
    for i, pl in enumerate(placements):
        safe = bounds[:, i] > radii
        if safe.all():
            n_safe += 1
            continue
        w, _ = provers[0].witness(*pl)
        if w is None:
            n_mixed += bool(safe.any())  # proven safe on some lattices, undecided on others
            continue
        # the witness is a true feasible pair at axis distance <= radii: no lattice may
        # prove the placement safe, and every bound stays below the witness's distance
        assert not safe.any(), (pl, bounds[:, i], w)
        assert (bounds[:, i] <= w["axis_distance_mm"] * MM + 1e-12).all()
        n_intersect += 1
    assert n_safe > 0 and n_intersect > 0  # both proven verdicts occur (the test can fail)
    # (in the JUnit XML: proven safe / proven intersect on every lattice, and safe on some
    # lattices but undecided on others; the rest are undecided on every lattice)
    record_property("lattice_verdicts", {"safe": n_safe, "intersect": n_intersect,
                                         "safe_or_undecided": n_mixed})  # fmt: skip


def _placement_json(capsys, *argv: str) -> tuple[int, dict]:
    from commands.cli import main

    rc = main(["placement", "--json", "--quiet", *argv])
    return rc, json.loads(capsys.readouterr().out)


def test_cli_reports_certified_verdicts_with_evidence(capsys):
    rc, out = _placement_json(capsys)
    assert rc == 1 and out["criterion"] == "certified"  # 13b, 13c are not proven safe
    got = {p["expected"]: p for p in out["placements"]}
    assert got["safe"]["verdict"] == "proven_safe"
    ev = got["safe"]["evidence"]
    assert ev["lower_bound_mm"] > ev["radii_sum_mm"] and ev["witness"] is None
    for exp in ("possible", "intersect"):
        assert got[exp]["verdict"] == "proven_intersect"
        assert got[exp]["evidence"]["witness"] is not None
        assert got[exp]["evidence"]["lower_bound_mm"] <= got[exp]["evidence"]["radii_sum_mm"]
    # condition (56) rides along, and is what --criterion paper reports
    assert [p["paper"]["verdict"] for p in out["placements"]] == ["safe", "possible", "intersect"]
    rc, paper = _placement_json(capsys, "--criterion", "paper")
    assert rc == 1 and [p["verdict"] for p in paper["placements"]] == [
        "safe", "possible", "intersect"]  # fmt: skip
    rc, one = _placement_json(capsys, "--pose", "Fig. 13a placement: areas safe")
    assert rc == 0 and one["placements"][0]["verdict"] == "proven_safe"


def test_cli_certified_refuses_certain(capsys):
    from commands.cli import main

    assert main(["placement", "--criterion", "certified", "--certain", "--quiet"]) == 2
    assert "--criterion paper" in capsys.readouterr().err
