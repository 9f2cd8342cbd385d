"""One run of ``multirobot reproduce``: the sections' steps in order, with progress and
timings, then the report's table."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from .problem1 import Problem1Section
from .problem2 import Problem2Section
from .report import ReportWriter
from .serial import SerialSection
from .settings import FIGURES, Progress, Row, mark_coarse_delta
from .workspace import WorkspaceSection

log = logging.getLogger(__name__)


class Reproduction(WorkspaceSection, SerialSection, Problem1Section, Problem2Section,
                   ReportWriter):  # fmt: skip
    """Runs every experiment (:meth:`run`), then writes the report (:meth:`write`)."""

    def steps(self) -> list[tuple[float, str, Callable[[Progress], None]]]:
        """(weight, name, function) of every step, in order (weights ~ seconds at δ = 5 mm)."""
        return [
            (50, "workspace ±90° / ±95°", self.step_workspace),
            (20, "z range of the covering box", self.step_z_ranges),
            (55, "det J sign, φ sweep, technological area", self.step_det_sweep),
            (2, "serial arm", self.step_serial),
            (15, "link-intersection scans", self.step_link_scans),
            (2, "problem 1", self.step_problem1),
            (35, "problem 2", self.step_problem2),
            (8, "interference speed", self.step_speed),
            (15, "pictures", self.step_pictures),
        ]

    def run(self) -> list[Row]:
        steps = self.steps()
        total = sum(w for w, _, _ in steps)
        done = 0.0
        t_all = time.perf_counter()
        for w, name, fn in steps:
            lo = done / total
            span = w / total

            def sub(frac: float, msg: str, lo=lo, span=span, name=name) -> None:
                if self.progress is not None:
                    self.progress(lo + span * min(max(frac, 0.0), 1.0), f"{name}: {msg}")

            sub(0.0, "start")
            t0 = time.perf_counter()
            fn(sub)
            self.timings[name] = time.perf_counter() - t0
            log.info("%s: %.1f s", name, self.timings[name])
            done += w
        self.timings["total"] = time.perf_counter() - t_all
        self.rows = mark_coarse_delta(self.build_rows(), self.settings.delta,
                                      self.scene.tripod.link_diameter)  # fmt: skip
        if self.progress is not None:
            self.progress(1.0, "done")
        return self.rows

    def build_rows(self) -> list[Row]:
        """The report's table in the paper's order (rows 1-12)."""
        return [
            *self._rows_workspace(),
            *self._rows_serial(),
            *self._rows_links(),
            *self._rows_problem1(),
            *self._rows_problem2(),
            *self._rows_speed(),
            *self._rows_problem2_time(),
            *self._rows_shipped(),
        ]

    def step_pictures(self, progress: Progress) -> None:
        out = self.out_dir
        import matplotlib

        matplotlib.use("Agg")
        jobs = [
            ("fig06", self._fig_workspace),
            ("fig08", self._fig_det),
            ("fig09", self._fig_swept),
            ("fig11", self._fig_serial),
            ("fig12", self._fig_problem1),
            ("fig13", self._fig_problem2),
        ]
        for k, (key, fn) in enumerate(jobs):
            progress(k / len(jobs), FIGURES[key])
            path = out / FIGURES[key]
            fn(path)
            self.files.append(path.name)
