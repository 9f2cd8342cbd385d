"""Colours of the viewer (RGB 0-255). Red means collision and nothing else is reddish, so
a picture can be checked for collisions by counting red pixels."""

from __future__ import annotations

COLLIDING = (230, 25, 25)  # a body in a colliding pair
COLLIDING_OPACITY = 0.35  # a colliding big body (turntable): see-through, outlined
LIMIT = (255, 170, 0)  # a leg outside [l_min, l_max] (amber)

LEG_OUTER = (60, 100, 165)  # tripod leg, outer tube (from D_i)
LEG_INNER = (135, 170, 215)  # tripod leg, inner rod (from E_i)
TRIANGLE = (95, 115, 150)  # platform / base triangle edges
TOOL = (55, 60, 70)  # the end-effector axis O O'
SERIAL = (35, 150, 115)  # serial arm links
GRIPPER = (25, 105, 80)  # its last link
PLATE = (170, 180, 195)
TURNTABLE = (175, 165, 145)
OBSTACLE = (140, 110, 185)
COLUMN = (120, 120, 125)
CLEARANCE = (200, 0, 200)  # magenta line between the two closest points

#: layer name -> (inner, boundary) colours
LAYERS = {
    "tripod_workspace": ((40, 110, 220), (150, 190, 250)),
    "tripod_area": ((0, 160, 185), (130, 215, 225)),
    "tripod_link_collisions": ((150, 60, 170), (205, 160, 215)),
    "tripod_workspace_swept": ((70, 80, 200), (165, 170, 240)),
    "tripod_area_swept": ((0, 130, 150), (120, 190, 200)),
    "serial_workspace": ((40, 160, 70), (160, 220, 165)),
    "serial_area": ((190, 160, 0), (235, 215, 120)),
}
DEFAULT_LAYER = ((110, 110, 110), (190, 190, 190))


def link_color(name: str) -> tuple[int, int, int]:
    """Resting colour of a link by name (:data:`kinematics.model.LINK_NAMES`)."""
    if name.startswith("leg"):
        return LEG_OUTER
    if name.startswith(("platform", "base")):
        return TRIANGLE
    if name == "tool":
        return TOOL
    if name == "serial3":
        return GRIPPER
    return SERIAL


def layer_colors(name: str) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    return LAYERS.get(name, DEFAULT_LAYER)


def css(rgb) -> str:
    return "rgb({},{},{})".format(*rgb)


#: viridis at 9 evenly spaced stops (no red: red means collision)
VIRIDIS = (
    (68, 1, 84), (71, 44, 122), (59, 81, 139), (44, 113, 142), (33, 144, 141),
    (39, 173, 129), (92, 200, 99), (170, 220, 50), (253, 231, 37),
)  # fmt: skip
HEAT_ERROR = (150, 150, 150)  # a design point recorded with an error
HEAT_BEYOND = (200, 225, 250)  # a distance beyond the placement checker's index margin
HEAT_PICKED = (20, 20, 30)  # outline of the picked design point
HEAT_BOARD = (225, 225, 230)  # the board under the heat map (takes the clicks)


def colormap(t):
    """(n,) values in [0, 1] -> (n, 3) uint8 RGB of :data:`VIRIDIS` (linear between stops)."""
    import numpy as np

    stops = np.asarray(VIRIDIS, dtype=np.float64)
    x = np.clip(np.asarray(t, dtype=np.float64), 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(x.astype(np.int64), len(stops) - 2)
    f = (x - i)[..., None]
    return np.rint(stops[i] * (1.0 - f) + stops[i + 1] * f).astype(np.uint8)


def css_gradient() -> str:
    """CSS linear-gradient of :data:`VIRIDIS` (the heat map legend's colour bar)."""
    return "linear-gradient(to right, " + ", ".join(css(c) for c in VIRIDIS) + ")"
