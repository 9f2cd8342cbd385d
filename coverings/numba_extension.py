"""Numba extension entry point: registers the Interval and Dual types before any compilation.

Numba calls every ``numba_extensions`` / ``init`` entry point (``pyproject.toml``) ahead of
the first compilation in a process (``numba.core.entrypoints.init_all``). Registering the
types and their ``math.*`` / operator overloads there means that the typing of every
jitted function sees the same registry whatever was imported first and whatever the
on-disk cache holds. Without it, loading a cached Interval specialisation in the middle of
compiling a float function imports :mod:`coverings.interval`, which adds overloads of
``math.sin`` while that compilation is typing ``math.sin`` ("Cannot unify
Function(<built-in function sin>) and Function(<built-in function sin>)").
"""

from __future__ import annotations


def init() -> None:
    """Import the modules that register numba types and overloads (idempotent)."""
    from . import dual, interval  # noqa: F401
