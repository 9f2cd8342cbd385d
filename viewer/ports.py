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


def serve_or_once(view, args, once_summary) -> int:
    """The end of ``multirobot view`` for any viewer (``server``, ``url``, ``serve()``,
    ``close()``): refuse a --port taken between the check and the bind, then print
    ``once_summary(view, note)`` and close (--once), or print the URL and serve."""
    from kinematics.params import ConfigError

    got = view.server.get_port()
    if args.port and got != args.port:
        view.close()
        raise ConfigError(f"--port {args.port}: in use; allowed: a free port, or 0 for any")
    note = moved_note(args, got)
    if args.once:
        try:
            print(once_summary(view, note))  # noqa: T201
        finally:
            view.close()
        return 0
    print(f"multirobot view: open {view.url}{note}  (Ctrl-C to stop)")  # noqa: T201
    view.serve()
    return 0
