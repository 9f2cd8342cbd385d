"""Parameter sweeps and placement optimisation of the cell on Dask (``dask.distributed``).

* :mod:`sweep.spec`: the sweep file (TOML) — scene, parameters (scene keys), design, outputs;
* :mod:`sweep.design`: grid / random / Sobol design points and their parameter hashes;
* :mod:`sweep.tasks`: what one task computes for a batch of design points (and the shared
  coverings it needs);
* :mod:`sweep.run`: the Dask client (LocalCluster by default) and the run loop;
* :mod:`sweep.store`: the results on disk (Parquet parts + the spec, resumable);
* :mod:`sweep.optimize`: ``multirobot optimize placement`` (coarse sweep + local refinement).
* :mod:`sweep.view`: ``multirobot view --sweep STORE``, a store as a heat map in the viewer.
"""

from __future__ import annotations

#: Version of the sweep file format and of the result store layout.
SCHEMA_VERSION = 1


def program_version() -> str:
    """``multirobot <package version>, coverings algorithm <ALGORITHM_VERSION>``: stored with
    every result so that results of another program version are recognised."""
    from importlib.metadata import PackageNotFoundError, version

    from coverings.store import ALGORITHM_VERSION

    try:
        v = version("multirobot")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        v = "unknown"
    return f"multirobot {v}, coverings algorithm {ALGORITHM_VERSION}, sweep schema {SCHEMA_VERSION}"
