"""Section 7 of the paper: the serial arm's workspace and technological area (row 6,
Fig. 11)."""

from __future__ import annotations

from pathlib import Path

from kinematics.params import MM

from .figures import _section, _section_legend
from .settings import FIGURES, Progress, Row
from .state import RunState


class SerialSection(RunState):
    """Step, row and picture of Section 7."""

    def step_serial(self, progress: Progress) -> None:
        from coverings.serial_workspace import serial_workspace

        sw = serial_workspace(self.scene)
        f = sw.figures()
        self.r["serial"] = {k: f[k] * 1e6 for k in (
            "workspace_certain_m2", "workspace_possible_m2", "area_certain_m2",
            "area_possible_m2")}  # fmt: skip
        self.v["serial"] = sw

    def _rows_serial(self) -> list[Row]:
        r = self.r
        rows: list[Row] = []
        se = r["serial"]
        rows.append(Row(
            "6", "Serial arm workspace and technological area (Sec. 7, Fig. 11)",
            "picture only",
            f"workspace certain {se['workspace_certain_m2']:.0f}, possible "
            f"{se['workspace_possible_m2']:.0f} mm²; area certain "
            f"{se['area_certain_m2']:.0f}, possible {se['area_possible_m2']:.0f} mm²",
            [], "no paper number",
            "s = (400, 265, 35) mm, θ1, θ2 ∈ [30°, 60°], θ3 ∈ [-180°, 180°], in the arm's "
            f"plane. Picture: {FIGURES['fig11']}.", dict(se),
        ))  # fmt: skip
        return rows

    def _fig_serial(self, path: Path) -> None:
        import matplotlib.pyplot as plt

        sw = self.v["serial"]
        fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
        _section(axes[0], sw.inner, sw.boundary, "(a) workspace of the gripper G", y_index=0,
                 labels=("x along the arm [mm]", "z [mm]"))  # fmt: skip
        _section(axes[1], sw.area_inner, sw.area_boundary, "(b) technological area",
                 y_index=0, labels=("x along the arm [mm]", "z [mm]"))  # fmt: skip
        from matplotlib.lines import Line2D

        for ax in axes:
            ax.plot([0], [0], "k^", ms=8)
        base = Line2D([], [], color="k", marker="^", ls="", label="A' (base joint)")
        fig.legend(handles=[*_section_legend(), base], loc="lower center", ncol=3, fontsize=9)
        fig.suptitle(f"Fig. 11-like: serial arm in its plane (origin A'); δ = "
                     f"{self.settings.delta / MM:g} mm")  # fmt: skip
        fig.tight_layout(rect=(0, 0.06, 1, 0.95))
        fig.savefig(path, dpi=100)
        plt.close(fig)
