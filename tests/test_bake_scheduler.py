"""``peopletex bake --scheduler ADDRESS`` at an address that is no working Dask scheduler.

Each case exits 2 with one line on stderr, no traceback, within CONNECT_SECONDS and a margin
for the command's start. The command runs as a subprocess so that its time is measured whole
and a hang ends in a failure, not a stuck test; the servers it is pointed at run here, in threads.
"""

from __future__ import annotations

import http.server
import socket
import subprocess
import sys
import threading
import time

import pytest

from peopletex.cli.bake import CONNECT_SECONDS, scheduler_url
from peopletex.errors import BakeError
from peopletex.sample_footage import generate, write_video

distributed = pytest.importorskip("distributed", reason="the cluster extra (peopletex[cluster]) is not installed")

MARGIN = 15.0  # the command's start (imports, slow on a loaded machine) and the attempt's cancellation


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    fp = generate(script=[("idle", 20), ("kick", 30), ("idle", 20), ("squat", 39)], size=(64, 48), seed=1,
                  background="green")
    return write_video(fp, tmp_path_factory.mktemp("scheduler") / "clip.mp4")


def _bake(clip, tmp_path, address):
    """rc, stderr and seconds of ``peopletex bake CLIP --scheduler ADDRESS`` in a process of its own."""
    start = time.monotonic()
    try:
        done = subprocess.run([sys.executable, "-m", "peopletex", "bake", str(clip), "-o", str(tmp_path / "a.ptex"),
                               "-q", "--scheduler", address], capture_output=True, text=True,
                              timeout=CONNECT_SECONDS + MARGIN + 2)
    except subprocess.TimeoutExpired:
        pytest.fail(f"--scheduler {address} still running after {CONNECT_SECONDS + MARGIN + 2} s")
    return done.returncode, done.stderr, time.monotonic() - start


def _one_line(rc, err):
    assert rc == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("peopletex bake: error: "), err


@pytest.fixture
def silent_port():
    """A port that accepts connections and never sends a byte."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.1)
    held, stop = [], threading.Event()

    def accept():
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:  # no connection this tenth of a second
                pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    stop.set()
    thread.join(5)
    server.close()
    for conn in held:
        conn.close()


class _AnswersAtOnce(http.server.BaseHTTPRequestHandler):
    """An HTTP server's answer to bytes it cannot parse: a 400, sent as soon as they arrive."""

    def handle(self):
        self.rfile.read1(65536)
        self.wfile.write(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\nConnection: close\r\n\r\n")


@pytest.fixture
def http_port():
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _AnswersAtOnce)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()
    thread.join(5)


def test_a_port_that_accepts_and_never_answers_fails_within_the_deadline(clip, tmp_path, silent_port):
    rc, err, seconds = _bake(clip, tmp_path, silent_port)
    _one_line(rc, err)
    assert f"{silent_port}: nothing answered as a Dask scheduler within {CONNECT_SECONDS} s" in err
    assert seconds < CONNECT_SECONDS + MARGIN


def test_an_http_server_is_not_a_scheduler(clip, tmp_path, http_port):
    # its "HTTP/1.1" read as a frame length was a numpy _ArrayMemoryError traceback
    rc, err, seconds = _bake(clip, tmp_path, http_port)
    _one_line(rc, err)
    assert f"{http_port}: what answers there is not a Dask scheduler" in err
    assert seconds < CONNECT_SECONDS + MARGIN


@pytest.mark.parametrize("scheme", ["ucx", "tls", "inproc"])
def test_schemes_other_than_tcp_are_refused(clip, tmp_path, scheme):
    rc, err, seconds = _bake(clip, tmp_path, f"{scheme}://127.0.0.1:8786")
    _one_line(rc, err)
    assert f"{scheme}:// is not supported; peopletex reaches a Dask scheduler over TCP only" in err


def test_addresses_are_read_as_tcp():
    assert scheduler_url("10.0.0.5:8786") == "tcp://10.0.0.5:8786"
    assert scheduler_url("tcp://host") == "tcp://host:8786"
    assert scheduler_url(" TCP://[::1]:9000 ") == "tcp://[::1]:9000"
    for bad in ["tcp://host:port", "tcp://:8786", "tcp://h:0", "tcp://h:70000", "::1:8786", "tcp://h/x:1", ""]:
        with pytest.raises(BakeError, match="not a scheduler address"):
            scheduler_url(bad)


@pytest.fixture
def scheduler():
    """A Dask scheduler on TCP in this process; ``workers`` of them join it."""
    clusters = []

    def start(workers):
        c = distributed.LocalCluster(n_workers=workers, processes=False, protocol="tcp", dashboard_address=None,
                                     silence_logs=40)
        clusters.append(c)
        return c.scheduler_address

    yield start
    for c in clusters:
        c.close()


def test_a_scheduler_with_no_workers_is_refused_within_the_deadline(clip, tmp_path, scheduler):
    address = scheduler(0)
    rc, err, seconds = _bake(clip, tmp_path, address)
    _one_line(rc, err)
    assert f"the scheduler at {address} has no workers; start one with 'dask worker {address}'" in err
    assert seconds < CONNECT_SECONDS + MARGIN


def test_a_scheduler_with_a_worker_bakes(clip, tmp_path, scheduler, capsys):
    from peopletex import cli

    address = scheduler(1)
    rc = cli.main(["bake", str(clip), "-o", str(tmp_path / "a.ptex"), "-q", "--scheduler",
                   address.removeprefix("tcp://")])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "a.ptex").exists()
    assert not [t for t in threading.enumerate() if t.name == "peopletex-scheduler-check"]
    with pytest.raises(ValueError):  # the bake's client is closed
        distributed.default_client()
