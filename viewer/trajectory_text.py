"""Plain-text summary of a trajectory check, shown by the trajectory player's status panel
and printed by ``multirobot trajectory check`` (no viser import)."""

from __future__ import annotations

from kinematics.params import MM


def report_lines(rep) -> list[str]:
    """Plain-text summary of a :class:`kinematics.trajectory_check.TrajectoryReport` (mm, s)."""
    tr, c = rep.trajectory, rep.certificate
    out = [
        f"trajectory {tr.name}: {len(tr.times)} waypoints, {tr.duration:.4g} s, "
        f"{tr.interpolation} interpolation",
        f"checked {rep.n_samples} samples in {rep.seconds:.3f} s (margin {c.margin / MM:g} mm, "
        f"floor {c.floor / MM:g} mm, {c.rounds} refinement rounds"
        + (f", clearance < {c.safety / MM:g} mm counts as collision)" if c.safety else ")"),
    ]
    fc = rep.first_collision
    if fc is None:
        out.append("no collision")
    else:
        since = "from the start" if fc.free_until is None else f"free until {fc.free_until:.7g} s"
        out.append(f"COLLISION at t = {fc.first:.7g} s: {', '.join(fc.pairs)} ({since})")
        for k, e in enumerate(rep.collisions, 1):
            until = "the end" if e.free_from is None else f"{e.free_from:.7g} s"
            out.append(
                f"  collision {k}: t {e.first:.7g} .. {e.last:.7g} s (free again from {until}): "
                f"{', '.join(e.all_pairs)}; deepest {e.min_clearance / MM:.3f} mm"
            )
    out.append(
        f"minimum clearance {rep.min_clearance / MM:.3f} mm at t = {rep.min_time:.7g} s "
        f"({rep.min_pair}); certified ≥ {rep.lower_bound / MM:.3f} mm over the whole motion"
    )
    if rep.proven_free:
        out.append("proof: complete — no collision anywhere between the samples")
    else:
        why = "the motion collides" if rep.collisions else "near-contacts"
        out.append(f"proof: incomplete ({why})")
    if c.truncated:
        out.append("refinement stopped at its sample / round limit: unproven intervals remain")
    if rep.near_contacts:
        out.append("near-contacts (refinement reached the floor without proof, plain sampling):")
        for n in rep.near_contacts:
            out.append(f"  t {n.t0:.7g} .. {n.t1:.7g} s: clearance {n.min_clearance / MM:.4f} mm"
                       f" ({n.pair})")  # fmt: skip
    if rep.limit_violations:
        out.append("tripod limits broken:")
        for v in rep.limit_violations:
            out.append(f"  t {v.t0:.7g} .. {v.t1:.7g} s: {'; '.join(v.limits)}")
            out.extend(f"    {d}" for d in v.detail)
    else:
        out.append("tripod limits ok")
    return out
