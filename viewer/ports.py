"""The viewer's default port and the note printed when it was busy (no viser import: the
command line reads :data:`DEFAULT_PORT` while parsing)."""

from __future__ import annotations

#: port of ``view`` without --port; if it is busy the viewer takes the next free one
DEFAULT_PORT = 8080


def moved_note(args, url_port: int) -> str:
    """'' or a note that the default port was busy and the server took another."""
    if args.port is None and url_port != DEFAULT_PORT:
        return f" (port {DEFAULT_PORT} is in use: serving on {url_port})"
    return ""
