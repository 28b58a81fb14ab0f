"""The live view (docs/architecture.md, "Live view"): a session streams to a Rerun gRPC
server the test starts with the SDK (``serve_grpc`` on localhost), and a client of that
server, the ``rerun`` binary saving what it receives (what a viewer would show), gets the
images, the boxes, the plan and the steps, with the blueprint, while the session's own
``.rrd`` file is still written. A resumed session goes on under the same recording id in
the server and in its second file, and the review tells both parts as one session.
No display, no network beyond 127.0.0.1; plans under an expansion budget."""

from __future__ import annotations

import io
import socket
import subprocess
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import rerun as rr
import rerun.chunk as rc
import rerun_cli

from dbrp_console import recording
from dbrp_console.app import build_parser
from dbrp_console.camera import Box2D
from dbrp_console.cli import main as dbrp
from dbrp_console.commands.live import viewer_options
from dbrp_console.headless import RunOptions, run_headless
from dbrp_console.recording import APP_ID
from dbrp_console.review import format_review, read_recording, session_recordings
from dbrp_console.session import ConnectConfig, Session, SessionError
from dbrp_console.viewer import VIEWER_PATHS
from tests.console.conftest import BUDGET, DEMO, SETTINGS
from tests.console.fakes import FakeDriver

pytestmark = pytest.mark.xdist_group("rerun-viewer")  # one viewer process at a time

RERUN = Path(rerun_cli.__file__).parent / "rerun"
WAIT = 30.0  # s for the server's client to hand over what it received (I/O, not planning)
SEEN = {"/camera/target/image", "/camera/target/detections", "/plan/path", "/events/step"}


def _serve(srv: rr.RecordingStream, port: int) -> str:
    """Serve ``srv`` over gRPC on ``port``: Rerun 0.47 renamed ``serve_grpc`` to
    ``serve_relay`` (with the "/relay" path) and warns at the old name."""
    if "/relay" in VIEWER_PATHS:
        return srv.serve_relay(grpc_port=port, server_memory_limit="64MiB")
    return srv.serve_grpc(grpc_port=port, server_memory_limit="64MiB")


def _server() -> tuple[rr.RecordingStream, str]:
    """A Rerun gRPC server in this process (it lives as long as the returned stream)."""
    srv = rr.RecordingStream("dbrp-test-server")
    return srv, _serve(srv, 0)


def _received(url: str, out: Path, want: set[str], steps: int) -> tuple[dict, list]:
    """What a viewer connecting to ``url`` receives: ``rerun URL --save OUT`` until the
    console's store in OUT holds every entity in ``want`` and ``steps`` step reports.
    Returns ({entity: rows}, the step and decision texts) and fails when it never does."""
    proc = subprocess.Popen(
        # its own free port: the viewer binary also listens for SDKs (default 9876), and
        # two viewers of parallel tests must not collide there
        [str(RERUN), url, "--save", str(out), "--port", str(_free_port())],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    got: dict = {}
    texts: list = []
    try:
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            time.sleep(0.3)
            if not out.exists() or out.stat().st_size == 0:
                continue
            got, texts = _read(out)
            if want <= set(got) and sum(" done" in t for t in texts) >= steps:
                return got, texts
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    pytest.fail(f"the server's client received only {sorted(got)} and {texts}")


def _read(path: Path) -> tuple[dict, list]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = rc.RrdReader(path)
        ours = [s for s in reader.recordings() if s.application_id == APP_ID]
        if not ours:
            return {}, []
        rows: dict = {}
        texts: list = []
        for ch in reader.stream(store=ours[0]):
            rb = ch.to_record_batch()
            rows[ch.entity_path] = rows.get(ch.entity_path, 0) + rb.num_rows
            if ch.entity_path in ("/events/step", "/events/decision"):
                texts += [t for v in rb.column("TextLog:text").to_pylist() for t in v or []]
    return rows, texts


def _stores(path: Path) -> tuple[list, list]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = rc.RrdReader(path)
        return (
            [(s.application_id, s.recording_id) for s in reader.recordings()],
            [s.application_id for s in reader.blueprints()],
        )


def _session_through(s: Session) -> int:
    """Capture (an image with boxes), load the demo's objects, plan, execute, finish."""
    img = np.full((48, 64, 3), 90, np.uint8)
    s.capture_image("target", img, [Box2D("bowl-1 bowl", 4, 5, 20, 10, 0.9)])
    s.load_scene_file(DEMO)
    s.confirm_scene()
    assert s.plan().plan is not None
    seg = s.choose_plan("strap+ds")
    s.run_all()
    s.finish()
    return len(seg.steps)


def test_connect_streams_images_boxes_plan_and_steps_and_resume_keeps_the_id(tmp_path):
    srv, url = _server()
    root = tmp_path / "live"
    s = Session.create(root, ConnectConfig(driver="serial", port="fake"), connect_viewer=url)
    s.planner.settings = SETTINGS
    s.attach_driver(FakeDriver())
    try:
        steps = _session_through(s)
    finally:
        s.close()
    got, texts = _received(url, tmp_path / "viewer.rrd", SEEN, steps)
    print(f"\nviewer side received (entity: rows): {dict(sorted(got.items()))}")
    print(f"viewer side step reports: {[t for t in texts if ' done' in t]}")
    assert got["/camera/target/image"] == 1 and got["/camera/target/detections"] == 1
    assert sum(" done" in t for t in texts) == steps
    recs, blueprints = _stores(tmp_path / "viewer.rrd")
    assert (APP_ID, s.state.recording_id) in recs and APP_ID in blueprints
    local, _ = _read(root / "recording.rrd")  # the file is written all the same
    assert set(local) >= SEEN

    # resume: a second file, the same recording id, here and in the server
    r = Session.resume(root, connect_viewer=url)
    try:
        r.decide("resumed for the live-view test")
    finally:
        r.close()
    assert [p.name for p in session_recordings(root)] == ["recording.rrd", "recording.part2.rrd"]
    assert _stores(root / "recording.part2.rrd")[0] == [(APP_ID, s.state.recording_id)]
    review = read_recording(session_recordings(root))
    assert review.recording_ids == [s.state.recording_id] * 2
    text = format_review(review)
    print(text.splitlines()[0])
    print(text.splitlines()[-1])
    assert f"2 parts of one session (recording id {s.state.recording_id})" in text
    assert "the viewer joins the parts into one recording" in text
    assert any("session resumed" in e.text for e in review.events)
    got2, texts2 = _received(url, tmp_path / "viewer2.rrd", SEEN | {"/events/decision"}, steps)
    assert "resumed for the live-view test" in texts2  # the second part, on the same id
    recs2, _ = _stores(tmp_path / "viewer2.rrd")
    assert [r for r in recs2 if r[0] == APP_ID] == [(APP_ID, s.state.recording_id)]
    del srv


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_viewer_flag_spawns_on_its_port_and_streams_there(tmp_path, monkeypatch):
    """``--viewer --viewer-port P``: the launcher is asked for port P (here it starts a
    gRPC server there instead of a window) and the whole run streams to it."""
    port = _free_port()
    servers: list = []

    def launch(p: int, rec) -> None:
        srv = rr.RecordingStream("dbrp-test-viewer")
        _serve(srv, p)
        servers.append((p, srv))

    monkeypatch.setattr(recording, "launch_viewer", launch)
    args = build_parser().parse_args(["--viewer", "--viewer-port", str(port)])
    assert viewer_options(args) == {"connect_viewer": None, "viewer_port": port}
    out = io.StringIO()
    opts = RunOptions(
        driver="serial", port="fake", scene=str(DEMO), session_dir=str(tmp_path / "run")
    )
    opts.budget, opts.viewer_port = BUDGET, port
    assert run_headless(opts, out, driver=FakeDriver()) == 0, out.getvalue()
    assert [p for p, _ in servers] == [port]
    steps = sum(1 for line in out.getvalue().splitlines() if line.startswith("  step "))
    got, _ = _received(recording.viewer_url(port), tmp_path / "v.rrd", SEEN - _IMAGES, steps)
    assert got["/events/finish"] >= 1


_IMAGES = {"/camera/target/image", "/camera/target/detections"}  # a scene-file run has none


def test_a_viewer_that_never_comes_up_is_named(tmp_path, monkeypatch):
    """No display (or no binary): ``spawn`` returns, nothing listens; the session says so."""
    port = _free_port()
    monkeypatch.setattr(recording.rr, "spawn", lambda **kw: None)
    with pytest.raises(SessionError, match=f"did not come up on port {port}"):
        Session.create(tmp_path / "n", ConnectConfig(), viewer_port=port)


def test_viewer_and_connect_refused_together_and_a_bad_port_is_named(tmp_path, capsys):
    base = ["run", "--driver", "sim", "--scene", str(DEMO), "--yes"]
    with pytest.raises(SystemExit):
        dbrp(base + ["--viewer", "--connect", "rerun+http://127.0.0.1:9/proxy"])
    assert "not allowed with argument" in capsys.readouterr().err
    code = dbrp(base + ["--viewer", "--viewer-port", "0", "--session-dir", str(tmp_path / "b")])
    assert code == 2
    assert "--viewer: --viewer-port: 0 is not a TCP port" in capsys.readouterr().err
