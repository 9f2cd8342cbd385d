"""Rigid-body poses for the scene graph: rotation matrices <-> wxyz quaternions (viser's
order), the rotation that turns a mesh's +z axis onto a link's axis, 4x4 transforms.

Display helpers only: every point they are applied to comes from :mod:`kinematics`.
"""

from __future__ import annotations

import numpy as np

IDENTITY_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


def wxyz_z_to(directions: np.ndarray) -> np.ndarray:
    """Quaternions (wxyz) of the shortest rotations taking +z onto each direction.

    Args:
        directions: (N, 3) nonzero vectors (need not be unit).

    Returns:
        (N, 4) unit quaternions, wxyz. A direction along -z gives a half turn about x.
    """
    d = np.asarray(directions, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    # q = (1 + z·d, z × d) normalised; z × d = (-d_y, d_x, 0)
    q = np.stack([1.0 + d[..., 2], -d[..., 1], d[..., 0], np.zeros(d.shape[:-1])], axis=-1)
    n = np.linalg.norm(q, axis=-1)
    flip = n < 1e-9
    q /= np.where(flip, 1.0, n)[..., None]
    q[flip] = (0.0, 1.0, 0.0, 0.0)
    return q


def wxyz_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Unit quaternion (wxyz) of a 3x3 rotation matrix (Shepperd's method)."""
    m = np.asarray(rot, dtype=np.float64)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        v = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        v = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        v = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        v = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    q = np.array(v, dtype=np.float64)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def matrix_from_wxyz(wxyz) -> np.ndarray:
    """3x3 rotation matrix of a unit quaternion (wxyz)."""
    w, x, y, z = (float(v) for v in np.asarray(wxyz, dtype=np.float64) / np.linalg.norm(wxyz))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def transform(wxyz=IDENTITY_WXYZ, position=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 homogeneous transform p_parent = T @ p_local of a viser pose."""
    t = np.eye(4)
    t[:3, :3] = matrix_from_wxyz(wxyz)
    t[:3, 3] = np.asarray(position, dtype=np.float64)
    return t


def frame_from_points(origin, x_point, z_point) -> tuple[np.ndarray, np.ndarray]:
    """Pose (wxyz, position) of the frame with origin ``origin``, x axis towards
    ``x_point`` and z axis towards ``z_point`` (re-orthogonalised, z kept)."""
    o = np.asarray(origin, dtype=np.float64)
    z = np.asarray(z_point, dtype=np.float64) - o
    z /= np.linalg.norm(z)
    x = np.asarray(x_point, dtype=np.float64) - o
    x -= z * (x @ z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return wxyz_from_matrix(np.column_stack([x, y, z])), o


def send_pose(handle, wxyz, position) -> None:
    """Pose a viser scene node: (4,) wxyz, (3,) position (the handle's ``wxyz`` and
    ``position`` read back the new values).

    Same messages as assigning ``handle.wxyz`` and ``handle.position``, without viser's own
    unchanged-test (two ``np.allclose`` per node, ~40 % of a slider callback): callers
    send only the poses that changed."""
    from viser import _messages  # viser 1.1 message classes (what the setters queue)

    impl = handle._impl
    w0, w1, w2, w3 = (float(v) for v in wxyz)
    p0, p1, p2 = (float(v) for v in position)
    w, p = (w0, w1, w2, w3), (p0, p1, p2)
    impl.wxyz[:] = w
    impl.position[:] = p
    queue = impl.api._queue_scene_message
    queue(_messages.SetOrientationMessage(impl.name, w))
    queue(_messages.SetPositionMessage(impl.name, p))
