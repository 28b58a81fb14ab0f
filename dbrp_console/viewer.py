"""The live Rerun view: checking a viewer's address, and spawning the viewer the SDK
ships (``dbrp-console --viewer``, ``dbrp run --viewer``). The recording itself is
:mod:`dbrp_console.recording`; see docs/architecture.md ("Live view")."""

from __future__ import annotations

from pathlib import Path

import rerun as rr

VIEWER_SCHEMES = ("rerun", "rerun+http", "rerun+https")
VIEWER_EXAMPLE = "rerun+http://127.0.0.1:9876/proxy"
VIEWER_PORT = 9876  # where ``--viewer`` spawns (or finds) the local viewer


def _viewer_paths(version: str) -> tuple[str, ...]:
    """The viewer endpoint's paths a Rerun SDK of ``version`` accepts: "/proxy" up to
    0.46; 0.47 named it "/relay" and still accepts "/proxy" (the one the console writes)."""
    try:
        major, minor = (int(v) for v in version.split(".")[:2])
    except ValueError:
        return ("/proxy",)
    return ("/proxy", "/relay") if (major, minor) >= (0, 47) else ("/proxy",)


VIEWER_PATHS = _viewer_paths(rr.__version__)


class ViewerURLError(ValueError):
    """The Rerun viewer address is not one Rerun can connect to; the message says why."""


def check_viewer_url(url: str) -> None:
    """Refuse a viewer address Rerun would reject: SCHEME://HOST[:PORT]/proxy (or
    /relay, the name Rerun 0.47 gives the same endpoint)."""
    from urllib.parse import urlsplit

    parts = urlsplit(url)
    schemes = ", ".join(f"{s}://" for s in VIEWER_SCHEMES)
    if parts.scheme not in VIEWER_SCHEMES:
        raise ViewerURLError(
            f"{url!r}: the scheme must be one of {schemes} (e.g. {VIEWER_EXAMPLE})"
        )
    if not parts.hostname:
        raise ViewerURLError(f"{url!r}: no host (e.g. {VIEWER_EXAMPLE})")
    if parts.path.rstrip("/") not in VIEWER_PATHS or parts.query or parts.fragment:
        paths = " or ".join(VIEWER_PATHS)
        raise ViewerURLError(f"{url!r}: the path must be {paths} (e.g. {VIEWER_EXAMPLE})")


def viewer_url(port: int) -> str:
    """The proxy address of a viewer listening on this machine's ``port``."""
    return f"rerun+http://127.0.0.1:{port}/proxy"


def launch_viewer(port: int, recording: rr.RecordingStream) -> None:
    """Spawn the Rerun viewer listening on ``port`` (Rerun's own ``spawn``: a viewer
    already listening there is used as it is), the binary the ``rerun-sdk`` package ships
    when there is one, else ``rerun`` on the PATH. A viewer that does not come up (no
    binary, no display) is a :class:`ViewerURLError` saying what to do instead."""
    if not 0 < port < 65536:
        raise ViewerURLError(f"--viewer-port: {port} is not a TCP port (1-65535)")
    instead = f"start one yourself (rerun --port {port}) and give --connect {viewer_url(port)}"
    try:
        rr.spawn(
            port=port,
            connect=False,
            hide_welcome_screen=True,
            executable_path=_bundled_viewer(),
            recording=recording,
        )
    except Exception as exc:  # noqa: BLE001 - rerun raises assorted types (no binary, ...)
        why = str(exc).strip().splitlines()[0]
        raise ViewerURLError(
            f"cannot start the Rerun viewer on port {port} ({why}); {instead}"
        ) from None
    if not _listening(port):
        raise ViewerURLError(
            f"the Rerun viewer did not come up on port {port} (no display here?); {instead}"
        )


def _bundled_viewer() -> str | None:
    try:
        import rerun_cli
    except ImportError:
        return None
    exe = Path(rerun_cli.__file__).parent / "rerun"
    return str(exe) if exe.is_file() else None


def _listening(port: int) -> bool:
    import socket

    with socket.socket() as sock:
        sock.settimeout(1.0)
        return sock.connect_ex(("127.0.0.1", port)) == 0
