"""Tests of ``kinematics.trajectory``, ``motion_bounds``, ``certificate`` and
``trajectory_check``: the file format and its validation, the
interpolations, the Lipschitz bounds against finite differences of link points and
clearances, the certificate (collisions between coarse samples, proofs, near-contacts),
tripod-limit intervals and ``multirobot trajectory check``."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from commands.cli import main
from kinematics.certificate import BOUNDARY, COLLIDING, NEAR, PROVEN, certify
from kinematics.config import load_scene
from kinematics.interference import check_batch, check_detail, link_segments
from kinematics.model import CellModel
from kinematics.motion_bounds import (
    body_weights,
    box_tilt_radius,
    motion_bounds,
    tripod_tilt_radius,
)
from kinematics.params import DEG, MM, Q_FIELDS, ConfigError
from kinematics.trajectory import (
    Trajectory,
    field_ranges,
    load_trajectory,
    pchip_slopes,
    save_trajectory,
    trajectory_from_csv,
    trajectory_from_dict,
)
from kinematics.trajectory_check import check_trajectory
from kinematics.tripod import frame1_transform, tripod_points

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "assets" / "trajectories"
SEED = 4177


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def model(scene):
    return CellModel.from_scene(scene)


@pytest.fixture(scope="module")
def mb(model):
    return motion_bounds(model)


def pose(scene, name):
    return scene.pose_named(name).as_array()


def q_12b(scene):
    return pose(scene, "Fig. 12b: no intersection")


def q_12a(scene):
    return pose(scene, "Fig. 12a: links intersect")


def dense_first_collision(model, traj, n=200_001):
    """(first colliding time, min clearance) by brute-force sampling."""
    t = np.linspace(traj.times[0], traj.times[-1], n)
    r = check_batch(model, traj.at(t))
    hit = np.flatnonzero(r.collide)
    return (t[hit[0]] if hit.size else None), float(r.clearance.min()), t[1] - t[0]


# ------------------------------------------------------------------------ file format


def test_examples_load(scene):
    tr = load_trajectory(EXAMPLES / "through_fig12a.toml", scene)
    assert tr.interpolation == "pchip" and len(tr.times) == 3 and tr.duration == 4.0
    assert tr.columns == ("theta1", "theta2", "theta3")
    # columns not given come from the base pose; given ones are converted from degrees
    assert np.allclose(tr.q[:, [0, 1, 2, 3, 7, 8, 9]], q_12b(scene)[[0, 1, 2, 3, 7, 8, 9]])
    assert tr.q[1, 4] == pytest.approx(30 * DEG) and tr.q[1, 6] == pytest.approx(-20 * DEG)
    csv = load_trajectory(EXAMPLES / "lambda_swing.csv", scene)
    assert csv.interpolation == "linear" and csv.name == "lambda swing"
    assert csv.q[2, 9] == pytest.approx(150 * DEG) and csv.q[0, 4] == pytest.approx(30 * DEG)
    free = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    assert free.q[0, 7] == pytest.approx(-100 * MM) and free.q[2, 0] == pytest.approx(480 * MM)


def _toml(rows, **top):
    return {"interpolation": "linear", **top, "waypoints": rows}


@pytest.mark.parametrize(
    "data, words",
    [
        (_toml([{"t_s": 0, "z_mm": 500}, {"t_s": 0, "z_mm": 490}]),
         ["waypoints[1]", "t_s = 0 s must be > t_s = 0 s of waypoints[0]"]),
        (_toml([{"t_s": 0, "z_mm": 500}, {"t_s": 1, "z_mm": math.nan}]),
         ["waypoints[1]", "z_mm", "finite"]),
        (_toml([{"t_s": 0, "z": 500}, {"t_s": 1, "z": 490}]),
         ["waypoints[0]", "unknown column", "'z'", "z_mm"]),
        (_toml([{"t_s": 0, "theta1_deg": 40}, {"t_s": 1, "theta1_deg": 70}]),
         ["waypoints[1]", "theta1_deg = 70 deg", "[30, 60] deg", "serial.joint_"]),
        (_toml([{"t_s": 0, "z_mm": 500}, {"t_s": 1, "z_mm": 800}]),
         ["waypoints[1]", "z_mm = 800 mm", "[0, 700] mm"]),
        (_toml([{"t_s": 0, "z_mm": 500}, {"t_s": 1}]), ["waypoints[1]", "z_mm missing"]),
        (_toml([{"z_mm": 500}, {"t_s": 1, "z_mm": 500}]), ["waypoints[0]", "t_s missing"]),
        (_toml([{"t_s": 0, "z_mm": "high"}, {"t_s": 1, "z_mm": 500}]),
         ["waypoints[0]", "z_mm", "expected a number"]),
        (_toml([{"t_s": 0}, {"t_s": 1}], interpolation="cubic"), ["interpolation", "pchip"]),
        (_toml([{"t_s": 0}]), ["at least 2"]),
        (_toml([{"t_s": 0}, {"t_s": 1}], base_pose="nope"), ["base_pose", "nope"]),
        (_toml([{"t_s": 0}, {"t_s": 1}], speed=3), ["unknown key", "speed"]),
        (_toml([{"t_s": 0}, {"t_s": 1}], fixed={"x_mm": 5000}),
         ["x_mm = 5000 mm", "[-1000, 1000] mm", "constant"]),
        (_toml([{"t_s": 0}, {"t_s": 1}], fixed={"x": 0}), ["[fixed]", "unknown column"]),
    ],
)  # fmt: skip
def test_toml_validation_names_row_and_field(scene, data, words):
    with pytest.raises(ConfigError) as exc:
        trajectory_from_dict(data, scene, source="t.toml")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


@pytest.mark.parametrize(
    "text, words",
    [
        ("t_s,z_mm\n0,500\n1,abc\n", ["line 3", "z_mm = 'abc' is not a number"]),
        ("t_s,z_mm\n0,500\n1,500,3\n", ["line 3", "3 fields", "header has 2"]),
        ("# c\nt_s,zz_mm\n0,500\n1,500\n", ["line 2 (header)", "'zz_mm'"]),
        ("z_mm\n500\n500\n", ["t_s missing"]),
        ("t_s,z_mm\n0,500\n-1,500\n", ["line 3", "t_s = -1 s must be > t_s = 0 s"]),
        ("t_s,psi_deg\n0,0\n1,nan\n", ["line 3", "psi_deg = nan", "finite"]),
        ("t_s,psi_deg\n0,0\n1,120\n", ["line 3", "psi_deg = 120 deg", "[-90, 90] deg"]),
        ("# interpolation = spline\nt_s,z_mm\n0,500\n1,500\n", ["interpolation", "spline"]),
        ("t_s,z_mm,z_mm\n0,1,1\n1,1,1\n", ["duplicate column"]),
    ],
)
def test_csv_validation_names_line_and_field(scene, text, words):
    with pytest.raises(ConfigError) as exc:
        trajectory_from_csv(text, scene, source="t.csv")
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


@pytest.mark.parametrize("suffix", [".toml", ".csv"])
def test_save_load_round_trip(scene, tmp_path, suffix):
    tr = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    path = save_trajectory(tr, tmp_path / f"t{suffix}", comment="round trip\nsecond line")
    back = load_trajectory(path, scene)
    assert back.interpolation == tr.interpolation and back.name == tr.name
    assert np.array_equal(back.times, tr.times)
    assert np.allclose(back.q, tr.q, rtol=0, atol=1e-15)
    assert "# round trip" in path.read_text()


def test_missing_and_unknown_files(scene, tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_trajectory(tmp_path / "nope.toml", scene)
    (tmp_path / "t.json").write_text("{}")
    with pytest.raises(ConfigError, match="expected .toml or .csv"):
        load_trajectory(tmp_path / "t.json", scene)
    (tmp_path / "t.toml").write_text("t_s = [")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_trajectory(tmp_path / "t.toml", scene)


# ------------------------------------------------------------------------ interpolation


def _random_trajectory(rng, k, interpolation, scene):
    lo, hi = field_ranges(scene).T
    times = np.cumsum(rng.uniform(0.05, 2.0, k))
    q = rng.uniform(lo, hi, (k, 10))
    q[rng.random((k, 10)) < 0.2] = 0.0  # plateaus and repeated values
    q = np.clip(q, lo, hi)
    return Trajectory(times, q, interpolation)


@pytest.mark.parametrize("interpolation", ["linear", "pchip"])
def test_exact_at_waypoints_and_continuous(scene, interpolation):
    rng = np.random.default_rng(SEED)
    tr = _random_trajectory(rng, 12, interpolation, scene)
    assert np.array_equal(tr.at(tr.times), tr.q)  # exact, not approximately
    h = 1e-7
    left, right = tr.at(tr.times[1:-1] - h), tr.at(tr.times[1:-1] + h)
    assert np.abs(right - left).max() < 1e-5  # C0
    if interpolation == "pchip":  # C1: one-sided slopes agree with the Hermite derivatives
        d_left = (tr.at(tr.times[1:-1]) - tr.at(tr.times[1:-1] - h)) / h
        d_right = (tr.at(tr.times[1:-1] + h) - tr.at(tr.times[1:-1])) / h
        scale = 1 + np.abs(d_left).max()
        assert np.abs(d_left - d_right).max() / scale < 1e-4
        assert np.allclose(d_left, pchip_slopes(tr.times, tr.q)[1:-1], atol=1e-4 * scale)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(["linear", "pchip"]))
def test_segments_monotone_without_overshoot_and_speed_bounded(seed, interpolation):
    """Between two waypoints each coordinate is monotone (so its motion is |Δq|), stays
    between the waypoints' values, and never moves faster than segment_speed()."""
    scene = load_scene()
    rng = np.random.default_rng(seed)
    tr = _random_trajectory(rng, int(rng.integers(2, 8)), interpolation, scene)
    speed = tr.segment_speed()
    for k in range(len(tr.times) - 1):
        t = np.linspace(tr.times[k], tr.times[k + 1], 401)
        q = tr.at(t)
        d = np.diff(q, axis=0)
        tol = 1e-12 * (1 + np.abs(q).max())
        assert ((d >= -tol).all(axis=0) | (d <= tol).all(axis=0)).all()
        lo = np.minimum(tr.q[k], tr.q[k + 1]) - tol
        hi = np.maximum(tr.q[k], tr.q[k + 1]) + tol
        assert ((q >= lo) & (q <= hi)).all()
        assert (np.abs(d) / np.diff(t)[:, None] <= speed[k] * (1 + 1e-6) + 1e-9).all()


def test_pchip_matches_scipy():
    interpolate = pytest.importorskip("scipy.interpolate")
    rng = np.random.default_rng(SEED)
    t = np.cumsum(rng.uniform(0.1, 1, 9))
    y = rng.normal(size=(9, 10))
    y[3:5, 2] = 1.0
    tr = Trajectory(t, y, "pchip")
    s = np.linspace(t[0], t[-1], 1001)
    assert np.allclose(tr.at(s), interpolate.PchipInterpolator(t, y)(s), atol=1e-12)


def test_initial_samples_respect_margin(scene, mb):
    tr = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    piece, t = tr.initial_samples(mb.w_all, 2 * MM)
    assert (piece == 0).all() and (np.diff(t) > 0).all()
    assert set(tr.times) <= set(t)  # the waypoints are samples
    steps = np.abs(np.diff(tr.at(t), axis=0)) @ mb.w_all
    assert steps.max() <= 2 * MM * (1 + 1e-9)


# ------------------------------------------------------------------------ Lipschitz bounds


def _random_poses(rng, scene, n):
    lo, hi = field_ranges(scene).T
    return rng.uniform(lo, hi, (n, 10))


def _link_points(model, q):
    """(N, 13, 5, 3) points along every link's axis in frame 0 (ends, quarter points)."""
    seg = link_segments(model, q)
    u = np.linspace(0, 1, 5)[None, None, :, None]
    return seg[:, :, None, 0] * (1 - u) + seg[:, :, None, 1] * u


def _to_frame1(p0, phi, tp):
    rot, trans = frame1_transform(phi, tp.base_offset_x, tp.base_offset_y)
    return (p0 - trans) @ rot  # p1 = R^T (p0 - t)


def test_link_point_speeds_never_exceed_the_bounds(scene, model):
    """Finite differences of every link point (frame 0, and frame 1 for the tripod), for
    each Q field at random poses, stay below :func:`body_weights` (w0, w1)."""
    rng = np.random.default_rng(SEED)
    w0, w1 = body_weights(scene)
    q = _random_poses(rng, scene, 400)
    h = 1e-6
    p = _link_points(model, q)
    tp = scene.tripod
    worst = np.zeros((13, 10))
    for j in range(10):
        q2 = q.copy()
        q2[:, j] += h
        p2 = _link_points(model, q2)
        speed0 = np.linalg.norm(p2 - p, axis=3).max(axis=2) / h  # (N, 13)
        ok = np.isfinite(speed0).all(axis=1)
        nz = w0[:13, j] > 0
        worst[nz, j] = speed0[ok][:, nz].max(axis=0) / w0[:13, j][nz]
        assert (speed0[ok] <= w0[None, :13, j] * (1 + 1e-4) + 1e-7).all(), Q_FIELDS[j]
        # frame 1 for the tripod links
        for n in np.flatnonzero(ok)[:100]:
            a = _to_frame1(p[n, :10].reshape(-1, 3), q[n, 3], tp)
            b = _to_frame1(p2[n, :10].reshape(-1, 3), q2[n, 3], tp)
            s1 = np.linalg.norm(b - a, axis=1).reshape(10, 5).max(axis=1) / h
            assert (s1 <= w1[:10, j] * (1 + 1e-4) + 1e-7).all(), Q_FIELDS[j]
    # the bounds are not vacuous: some link point gets within a factor 5 of each bound
    assert (worst.max(axis=0)[[0, 1, 2, 3, 4, 5, 6, 7, 8, 9]] > 0.2).all()


def test_tilt_radii_bound_the_geometry(scene):
    rng = np.random.default_rng(SEED)
    tp = scene.tripod
    q = _random_poses(rng, scene, 20000)
    pts = tripod_points(q, tp.platform_radius, tp.base_radius, tp.tool_offset,
                        tp.base_offset_x)[:, 0]  # fmt: skip
    dist = np.hypot(pts[..., 0] + tp.base_offset_x, pts[..., 2])
    ok = np.isfinite(dist).all(axis=1)
    assert dist[ok].max() <= tripod_tilt_radius(tp) + 1e-12
    assert dist[ok].max() > 0.8 * tripod_tilt_radius(tp)
    shifted = dataclasses.replace(tp, base_offset_x=0.2)
    assert tripod_tilt_radius(shifted) >= tripod_tilt_radius(tp)
    lo, hi = scene.turntable.box_frame1()
    assert box_tilt_radius(lo, hi, 0.0) == pytest.approx(math.hypot(0.45, 0.04))


def test_pair_clearance_rates_never_exceed_pair_weights(scene, model, mb):
    """Per pair and field: |Δ clearance| / h ≤ pair weight (incl. the relative bounds:
    tripod pairs independent of φ, serial1–serial3 of θ1, λ, x_s, y_s)."""
    rng = np.random.default_rng(SEED + 1)
    q = _random_poses(rng, scene, 120)
    base = np.array([r.clearance for r in check_detail(model, q)])
    h = 1e-6
    for j in range(10):
        q2 = q.copy()
        q2[:, j] += h
        c2 = np.array([r.clearance for r in check_detail(model, q2)])
        rate = np.abs(c2 - base) / h
        ok = np.isfinite(rate).all(axis=1)
        assert (rate[ok] <= mb.pair_weights[None, :, j] * (1 + 1e-4) + 1e-6).all(), Q_FIELDS[j]
    names = model.pair_names()
    tri = names.index("leg1–leg2")
    s13 = names.index("serial1–serial3")
    assert mb.pair_weights[tri, 3] == 0.0  # φ turns the tripod rigidly
    assert (mb.pair_weights[s13, [4, 7, 8, 9]] == 0).all()
    # group weights dominate their pairs
    assert (mb.weights[mb.pair_group] >= mb.pair_weights).all()


# ------------------------------------------------------------------------ certificate


def test_collision_between_coarse_samples_is_found(scene, model):
    """The λ swing (serial1 cuts leg3 in 20 ms): plain 10 Hz sampling sees nothing, the
    certificate finds the collision where dense sampling puts it."""
    tr = load_trajectory(EXAMPLES / "lambda_swing.csv", scene)
    coarse = np.linspace(0, 1, 11)
    assert not check_batch(model, tr.at(coarse)).collide.any()
    assert not check_batch(model, tr.q).collide.any()  # the waypoints too
    rep = check_trajectory(scene, tr)
    fc = rep.first_collision
    assert fc is not None and fc.pairs == ("leg3–serial1",)
    t_dense, c_dense, dt = dense_first_collision(model, tr)
    assert fc.free_until < fc.first
    assert fc.free_until - dt <= t_dense <= fc.first + dt
    assert fc.first - fc.free_until < 1e-4
    assert rep.lower_bound <= c_dense <= rep.min_clearance  # sampled min and its bound
    assert rep.min_clearance - rep.lower_bound < 5 * MM
    assert not rep.proven_free and len(rep.collisions) == 1
    assert fc.free_from is not None and fc.last < fc.free_from < 0.53


def test_tripod_leg_sweeping_through_the_arm_is_found(scene, model):
    """The tripod lowers by 350 mm in one linear step: leg3 passes through serial1 only
    between the two (free) waypoints."""
    q0 = q_12b(scene)
    q1 = q0.copy()
    q1[0] = 150 * MM
    tr = Trajectory(np.array([0.0, 1.0]), np.stack([q0, q1]), "linear")
    assert not check_batch(model, tr.q).collide.any()
    rep = check_trajectory(scene, tr)
    t_dense, _, dt = dense_first_collision(model, tr)
    fc = rep.first_collision
    assert fc is not None and "leg3–serial1" in fc.pairs
    assert fc.free_until - dt <= t_dense <= fc.first + dt


def test_free_motion_is_proven_and_the_bound_holds(scene, model):
    tr = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    rep = check_trajectory(scene, tr)
    assert rep.proven_free and not rep.collisions and not rep.near_contacts
    assert (rep.certificate.iv_status == PROVEN).all()
    _, c_dense, _ = dense_first_collision(model, tr, n=100_001)
    assert 0 < rep.lower_bound <= c_dense <= rep.min_clearance + 1e-12
    # the intervals partition the motion
    iv = rep.certificate.iv_t
    assert iv[0, 0] == tr.times[0] and iv[-1, 1] == tr.times[-1]
    assert np.array_equal(iv[1:, 0], iv[:-1, 1])


def test_coarse_margin_is_refined_near_contacts(scene, model, mb):
    """With a coarse first step the certificate bisects exactly where clearance is small."""
    tr = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    cert = certify(mb, tr, margin=200 * MM)
    assert cert.rounds > 0 and (cert.iv_status == PROVEN).all()
    fine = certify(mb, tr, margin=1 * MM)
    assert len(cert.t) < len(fine.t)


def test_near_contact_is_reported_not_proven(scene, model):
    """A required clearance equal to the motion's minimum (at t = 0, less 10 nm): the
    refinement reaches the floor there without proof — a near-contact, not a collision."""
    tr = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    c0 = float(check_batch(model, tr.q[:1]).clearance[0])
    rep = check_trajectory(scene, tr, safety=c0 - 1e-8)
    assert not rep.collisions and not rep.proven_free
    assert len(rep.near_contacts) >= 1 and rep.near_contacts[0].t0 == 0.0
    assert rep.near_contacts[0].pair == "leg3–serial1"
    assert (rep.certificate.iv_status == NEAR).any()
    assert main(["trajectory", "check", str(EXAMPLES / "free_motion.toml"), "--quiet",
                 "--safety-mm", str((c0 - 1e-8) / MM)]) == 1  # fmt: skip


def test_statuses_of_a_colliding_motion(scene, mb):
    tr = load_trajectory(EXAMPLES / "through_fig12a.toml", scene)
    cert = certify(mb, tr)
    st_ = set(cert.iv_status.tolist())
    assert {PROVEN, COLLIDING, BOUNDARY} <= st_
    assert cert.collide[np.searchsorted(cert.t, 2.0)]  # Fig. 12a itself
    assert not cert.piece_free()[0]


def test_collision_from_the_start(scene):
    qa = q_12a(scene)
    tr = Trajectory(np.array([0.0, 1.0]), np.stack([qa, qa]), "linear")
    rep = check_trajectory(scene, tr)
    fc = rep.first_collision
    assert fc.free_until is None and fc.free_from is None and fc.first == 0.0


# ------------------------------------------------------------------------ tripod limits


def test_limit_intervals_are_located(scene):
    """z rises above what the legs reach (l_max = 600 mm): one interval, its ends where
    dense sampling puts the limit."""
    from kinematics.limits import tripod_limits

    q0 = q_12b(scene)
    q1 = q0.copy()
    q1[0] = 650 * MM
    q1[4] = 55 * DEG
    tr = Trajectory(np.array([0.0, 1.0, 2.0]), np.stack([q0, q1, q0]), "linear")
    rep = check_trajectory(scene, tr)
    assert len(rep.limit_violations) == 1
    v = rep.limit_violations[0]
    assert any("> l_max" in s for s in v.limits) and any("l_max = 600 mm" in d for d in v.detail)
    t = np.linspace(0, 2, 400_001)
    bad = ~tripod_limits(scene.tripod, tr.at(t)).ok
    assert v.t0 == pytest.approx(t[bad][0], abs=1e-5)
    assert v.t1 == pytest.approx(t[bad][-1], abs=1e-5)
    ok = load_trajectory(EXAMPLES / "free_motion.toml", scene)
    assert check_trajectory(scene, ok).limit_violations == ()


# ------------------------------------------------------------------------ CLI


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_check_exit_codes_and_text(capsys):
    code, out, _ = run(capsys, "trajectory", "check", str(EXAMPLES / "through_fig12a.toml"),
                       "--quiet")  # fmt: skip
    assert code == 1
    assert "COLLISION at t = 0.167" in out and "leg3–serial1" in out
    assert "proof: incomplete" in out and "tripod limits ok" in out
    code, out, _ = run(capsys, "trajectory", "check", str(EXAMPLES / "free_motion.toml"), "--quiet")
    assert code == 0
    assert "no collision" in out and "proof: complete" in out


def test_cli_check_json(capsys):
    code, out, _ = run(capsys, "trajectory", "check", str(EXAMPLES / "lambda_swing.csv"), "--json")
    assert code == 1
    d = json.loads(out)
    assert d["collides"] and d["first_collision"]["pairs"] == ["leg3–serial1"]
    assert 0.51 < d["first_collision"]["first_s"] < 0.53
    assert d["proof"] == "incomplete" and d["tripod_limits_ok"]
    assert d["min_clearance_mm"] < -20 and d["margin_mm"] == 5.0


def test_cli_bad_input_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t_s,theta1_deg\n0,40\n1,75\n")
    code, _, err = run(capsys, "trajectory", "check", str(bad))
    assert code == 2
    assert "line 3" in err and "theta1_deg = 75 deg" in err and "[30, 60] deg" in err
    with pytest.raises(SystemExit) as exc:  # refused while parsing
        main(["trajectory", "check", str(EXAMPLES / "free_motion.toml"), "--margin-mm", "0"])
    assert exc.value.code == 2
    assert "argument --margin-mm: 0 mm: allowed: a finite number in (0, 10000] mm" in (
        capsys.readouterr().err
    )


def test_out_of_range_file_reads_only_without_range_check(scene, tmp_path, capsys):
    bad = tmp_path / "far.csv"
    bad.write_text("t_s,theta1_deg,psi_deg\n0,40,0\n1,500,170\n")
    with pytest.raises(ConfigError, match=r"line 3: psi_deg = 170 deg outside") as exc:
        load_trajectory(bad, scene)
    assert "motion bounds hold within the scene's ranges" in str(exc.value)
    tr = load_trajectory(bad, scene, range_check=False)  # read, e.g. to plot it
    assert tr.q[1, Q_FIELDS.index("theta1")] == pytest.approx(500 * DEG)
    # but never checked: the certificate needs the ranges
    with pytest.raises(ConfigError, match=r"waypoint 1: psi_deg = 170 deg"):
        check_trajectory(scene, tr)
    code, out, err = run(capsys, "trajectory", "check", str(bad))
    assert code == 2 and out == "" and "psi_deg = 170 deg" in err
    with pytest.raises(SystemExit) as se:
        main(["trajectory", "check", str(bad), "--no-range-check"])
    assert (
        se.value.code == 2 and "unrecognized arguments: --no-range-check" in capsys.readouterr().err
    )


def test_cli_plan_start_goal_are_checked(capsys, tmp_path):
    out = str(tmp_path / "p.toml")
    for item, expect in [
        ("theta1_deg=500", "--start theta1_deg = 500 deg: outside the scene's range [30, 60]"),
        ("z_mm=nan", "--start: z_mm = nan mm: must be a finite number"),
        ("lambda_deg=1e308", "--start: pose.lam = "),
    ]:
        code, _, err = run(capsys, "trajectory", "plan", "--out", out, "--start", item)
        assert code == 2 and expect in err, err
    code, _, err = run(capsys, "trajectory", "plan", "--out", out, "--nodes", "500",
                       "--max-nodes", "100")  # fmt: skip
    assert code == 2 and "--max-nodes 100: must be >= --nodes (500)" in err
    code, _, err = run(capsys, "trajectory", "check", str(EXAMPLES / "free_motion.toml"),
                       "--margin-mm", "1", "--floor-mm", "2")  # fmt: skip
    assert code == 2 and "--floor-mm 2: must be <= --margin-mm (1 mm)" in err


def test_python_trajectory_out_of_range_is_refused(scene):
    """The bounds hold over the scene's ranges only: check_trajectory validates too."""
    q = np.tile(q_12b(scene), (2, 1))
    q[1, 1] = 120 * DEG
    with pytest.raises(ConfigError, match=r"waypoint 1: psi_deg = 120 deg"):
        check_trajectory(scene, Trajectory(np.array([0.0, 1.0]), q))


def test_sample_limit_truncates_and_says_so(scene, mb):
    tr = load_trajectory(EXAMPLES / "lambda_swing.csv", scene)
    n0 = len(tr.initial_samples(mb.w_all, 5 * MM)[1])
    cert = certify(mb, tr, max_samples=n0 + 3)
    assert cert.truncated and len(cert.t) <= n0 + 3
    assert not certify(mb, tr).truncated
    with pytest.raises(ConfigError, match="raise the margin"):
        certify(mb, tr, max_samples=n0 - 1)
