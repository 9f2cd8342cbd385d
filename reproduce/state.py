"""The state one run shares between its sections: the scene, the settings, the results
(plain numbers for the report) and the objects behind the pictures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kinematics.params import MM, Scene

from .settings import Progress, Row, Settings, variant


class RunState:
    """Base of the section classes combined in :class:`reproduce.run.Reproduction`."""

    def __init__(self, scene: Scene, settings: Settings, *, progress: Progress | None = None):
        self.base_scene = scene
        self.settings = settings
        self.scene = variant(scene, delta=settings.delta)
        self.progress = progress
        self.r: dict[str, Any] = {}  # results (plain numbers, strings)
        self.v: dict[str, Any] = {}  # voxel sets and other objects for the pictures
        self.timings: dict[str, float] = {}
        self.rows: list[Row] = []
        self.files: list[str] = []
        self.out_dir = Path("out/reproduce")  # where the pictures go (set by reproduce())

    def _zbox(self) -> str:
        z = self.scene.tripod.z_range
        return f"[{z[0] / MM:g}, {z[1] / MM:g}]"

    def _named(self, expects: tuple[str, ...]):
        out = []
        for e in expects:
            p = next((p for p in self.scene.poses if p.expect == e), None)
            out.append((e, p))
        return out
