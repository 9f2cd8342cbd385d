"""A URDF robot's visual meshes in the viewer (``viser.extras.ViserUrdf``), read from local
files only: ``package://`` references resolve through
:func:`kinematics.robots.urdf_chain.resolve_filename` (example-robot-data's install folder)."""

from __future__ import annotations

import logging

import viser

log = logging.getLogger(__name__)


def add_urdf(server: viser.ViserServer, robot, root: str):
    """Load ``robot.urdf_path`` (a :class:`~kinematics.robots.urdf_chain.UrdfChain`) under
    scene node ``root``.

    Returns:
        (ViserUrdf, order): ``order[i]`` = column of the robot's joint vector that drives
        the i-th actuated URDF joint (``ViserUrdf.update_cfg`` takes values in that order).
    """
    import yourdfpy
    from viser.extras import ViserUrdf

    from kinematics.robots.urdf_chain import resolve_filename

    path = robot.urdf_path

    def handler(fname: str) -> str:
        return str(resolve_filename(fname, path))

    urdf = yourdfpy.URDF.load(str(path), filename_handler=handler, load_meshes=True,
                              build_scene_graph=True)  # fmt: skip
    vu = ViserUrdf(server, urdf, root_node_name=root)
    names = [j.name for j in robot.joints]
    order = []
    for jn in vu.get_actuated_joint_names():
        if jn not in names:
            raise ValueError(f"URDF joint {jn!r} is not a joint of robot {robot.name}")
        order.append(names.index(jn))
    return vu, order
