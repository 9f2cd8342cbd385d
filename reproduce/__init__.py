"""``multirobot reproduce``: recompute every result of the paper's Sections 6-8 from a scene
and compare it with the paper's figure.

Writes into one directory:

* ``REPORT.md`` — a table (the paper's figure, ours, the ratio ours/paper, a verdict and a
  note on why they differ), the pictures, and the details behind each row;
* ``results.json`` — the same rows, machine-readable (numbers in the units of the table);
* ``fig06_workspace.png``, ``fig08_det_sign.png``, ``fig09_swept.png``, ``fig11_serial.png``,
  ``fig12_problem1.png``, ``fig13_problem2.png`` — pictures like the paper's figures (axes
  in mm).

Everything is computed by the packages (:mod:`coverings`, :mod:`kinematics`); this package
only chooses the parameters of each experiment, times them and writes the report.
``--quick`` runs at δ = 20 mm with fewer timing repetitions (for tests and a first look).

One module per section of the paper, each a class of steps, rows and pictures combined in
:class:`reproduce.run.Reproduction`: :mod:`reproduce.workspace` (Section 6),
:mod:`reproduce.serial` (Section 7), :mod:`reproduce.problem1` and :mod:`reproduce.problem2`
(Section 8); :mod:`reproduce.settings` (settings, rows, verdicts, names),
:mod:`reproduce.figures` (plotting helpers), :mod:`reproduce.report` (REPORT.md and
results.json).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from kinematics.params import Scene

from .run import Reproduction
from .settings import (
    DELTA_ROWS,
    FIGURES,
    PAPER,
    PAPER_DELTA,
    VERDICTS,
    Progress,
    Row,
    Settings,
    fmt_ratio,
    mark_coarse_delta,
    paper_link,
    paper_pair,
    ratio_verdict,
    variant,
)

__all__ = [
    "DELTA_ROWS",
    "FIGURES",
    "PAPER",
    "PAPER_DELTA",
    "VERDICTS",
    "Progress",
    "Reproduction",
    "Row",
    "Settings",
    "fmt_ratio",
    "mark_coarse_delta",
    "paper_link",
    "paper_pair",
    "ratio_verdict",
    "reproduce",
    "variant",
]


def reproduce(scene: Scene, out: str | Path, *, quick: bool = False,
              progress: Progress | None = None) -> Reproduction:  # fmt: skip
    """Run every experiment and write the report into ``out``; returns the run."""
    rep = Reproduction(scene, Settings.for_mode(quick), progress=progress)
    rep.out_dir = Path(out)
    rep.out_dir.mkdir(parents=True, exist_ok=True)
    rep.run()
    rep.write(rep.out_dir)
    return rep


# ------------------------------------------------------------------------------ CLI


def _reproduce(sub: argparse._SubParsersAction) -> None:
    """Registrar of ``multirobot reproduce`` (see :data:`commands.subcommands.REGISTRARS`)."""
    p = sub.add_parser(
        "reproduce",
        help="recompute the paper's Section 6-8 results and write REPORT.md with pictures",
    )
    p.add_argument("--scene", default=None, help="scene TOML file (default: the paper's scene)")
    p.add_argument("--out", default="out/reproduce", help="directory (default ./out/reproduce)")
    p.add_argument("--quick", action="store_true",
                   help="δ = 20 mm and fewer timing repetitions (under a minute)")  # fmt: skip
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    def run(args) -> int:
        from commands.cli import _load
        from commands.subcommands import TqdmProgress

        scene = _load(args)
        bar = TqdmProgress("reproduce", disable=args.quiet)
        try:
            rep = reproduce(scene, args.out, quick=args.quick, progress=bar)
        finally:
            bar.close()
        counts: dict[str, int] = {}
        for r in rep.rows:
            key = next(v for v in sorted(VERDICTS, key=len, reverse=True)
                       if r.verdict.startswith(v))  # fmt: skip
            counts[key] = counts.get(key, 0) + 1
        summary = ", ".join(f"{k} {v}" for k, v in counts.items())
        print(f"wrote {Path(args.out) / 'REPORT.md'} ({len(rep.rows)} rows: {summary}; "  # noqa: T201
              f"{rep.timings['total']:.0f} s)")  # fmt: skip
        return 0

    p.set_defaults(func=run)
