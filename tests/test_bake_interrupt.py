"""A bake on a process pool that is killed or interrupted leaves no process and no file behind.

Each test starts ``peopletex bake --workers 2`` in its own process group on a
clip of several chunks, waits for its pool workers, then kills it (SIGKILL,
which it cannot catch) or interrupts it twice (Ctrl-C, SIGTERM), and looks at
what is left in /proc and in the output folder.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from peopletex.sample_footage import generate, write_video

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the processes from /proc")

GONE_WITHIN = 15.0  # seconds a killed bake's processes may take to go (a loaded machine is slow; the failure guarded against is a bake that never ends)


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    # 1500 frames: chunks of 600, 600 and 300 (the last cut in three), about two seconds of work each
    fp = generate(n_frames=1500, size=(160, 120), seed=3, background="green")
    return write_video(fp, str(tmp_path_factory.mktemp("interrupt") / "clip.mp4"))


def _stat(pid: int) -> list[str] | None:
    """The fields of /proc/PID/stat after the command's name (state, ppid, pgrp, ...); None if gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return text.rsplit(")", 1)[1].split()


def _alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")  # a zombie has ended; only its entry waits to be reaped


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _ignores_ctrl_c(pid: int) -> bool:
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return False
    ignored = int(next(line for line in lines if line.startswith("SigIgn:")).split()[1], 16)
    return bool(ignored & (1 << (signal.SIGINT - 1)))


def _processes(where) -> list[int]:
    out = []
    for name in os.listdir("/proc"):
        if name.isdigit() and (st := _stat(int(name))) is not None and st[0] not in ("Z", "X") and where(st):
            out.append(int(name))
    return out


def _ctrl_c_as_in_a_terminal() -> None:
    """In the bake's child: Ctrl-C's default action, as a shell gives a command it runs in the
    foreground. A test run started in the background of a non-interactive shell inherits SIGINT
    ignored, and Python then never raises KeyboardInterrupt for it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(clip, out: Path) -> tuple[subprocess.Popen, list[int]]:
    """The bake, started in its own process group, and its two pool workers once both have started."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "peopletex", "bake", str(clip), "-o", str(out), "--segment", "chroma",
         "--workers", "2", "-q"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_ctrl_c_as_in_a_terminal)
    deadline = time.monotonic() + 30
    workers: list[int] = []
    while time.monotonic() < deadline and proc.poll() is None:
        children = _processes(lambda st: int(st[1]) == proc.pid)
        workers = [pid for pid in children if b"spawn_main" in _cmdline(pid)]
        if len(workers) == 2 and all(_ignores_ctrl_c(pid) for pid in workers):  # their initializer has run
            break
        time.sleep(0.05)
    if len(workers) != 2:
        _kill_all(proc)
        pytest.fail(f"the bake's two pool workers did not start (exit status {proc.returncode})")
    time.sleep(1.0)  # the workers well into their first chunks
    assert proc.poll() is None, "the bake ended before it could be stopped"
    return proc, workers


def _group(pgid: int) -> list[int]:
    """The live processes of the process group ``pgid`` (the bake's: its workers and resource tracker)."""
    return _processes(lambda st: int(st[2]) == pgid)


def _wait_gone(pids, seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while (left := [p for p in pids if _alive(p)]) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


def _kill_all(proc: subprocess.Popen) -> None:
    """Whatever of the bake's process group is left, killed (orphaned workers hold its pipes open)."""
    for pid in _group(proc.pid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.kill()
    try:
        proc.communicate(timeout=10)
    except (ValueError, OSError, subprocess.TimeoutExpired):  # read already, or held open still
        pass


def _no_temporaries(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir())


def test_a_killed_bake_takes_its_workers_with_it(clip, tmp_path):
    out = tmp_path / "out" / "a.ptex"
    out.parent.mkdir()
    proc, workers = _start(clip, out)
    group = _group(proc.pid)
    assert set(workers) <= set(group)
    try:
        proc.kill()  # SIGKILL: what the OOM killer and a CI timeout send; nothing in the bake runs after it
        proc.wait()
        left = _wait_gone(group, GONE_WITHIN)
        assert left == [], f"processes of the killed bake still running {GONE_WITHIN:g} s later: {left}"
        assert _group(proc.pid) == []
        # nobody holds the bake's pipes any more: a pipeline around it (bake | tail) returns
        proc.communicate(timeout=1)
        assert _no_temporaries(out) == []
    finally:
        _kill_all(proc)


INT, TERM = (signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")


@pytest.mark.parametrize("sig, status, word, to, gap", [
    (*INT, "process", 0.5), (*INT, "group", 0.5), (*INT, "group", 0.02), (*TERM, "process", 0.5),
    (*TERM, "process", 0.02)])
def test_a_second_signal_ends_the_bake_within_seconds(clip, tmp_path, sig, status, word, to, gap):
    out = tmp_path / "out" / "a.ptex"
    out.parent.mkdir()
    proc, workers = _start(clip, out)
    # to the bake, or to its whole group as a terminal sends Ctrl-C (the workers and the resource tracker too)
    send = (lambda: proc.send_signal(sig)) if to == "process" else (lambda: os.killpg(proc.pid, sig))
    try:
        send()
        time.sleep(gap)  # the second while the first still unwinds the bake, where it has not ended yet
        if proc.poll() is None:
            send()
        try:
            _, err = proc.communicate(timeout=GONE_WITHIN)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the bake still runs {GONE_WITHIN:g} s after the second signal")
        # its status for the signal, or killed by the second signal once the bake had unwound (the shell's
        # $? is the same 128 + signal number for both)
        assert proc.returncode in (status, -sig), (proc.returncode, err[-2000:])
        assert err.strip() == f"peopletex bake: {word}", err[-2000:]  # one line, no traceback
        assert _wait_gone(workers, GONE_WITHIN) == []
        assert _group(proc.pid) == []
        assert _no_temporaries(out) == []
    finally:
        _kill_all(proc)


def test_the_first_stop_signal_unwinds_the_next_is_dropped_and_a_third_ends_the_process():
    # the second signal comes while the first unwinds the command; raised there (in a finalizer, say) it
    # was printed as "Exception ignored ..." and cut the clean-up short
    code = (
        "import os, signal, time\n"
        "from peopletex.cli import _StopSignals, _Terminated\n"
        "s = _StopSignals(); s.install()\n"
        "try:\n"
        "    os.kill(os.getpid(), signal.SIGTERM); time.sleep(5); print('not raised')\n"
        "except _Terminated:\n"
        "    print('unwinding', flush=True)\n"
        "    os.kill(os.getpid(), signal.SIGTERM); time.sleep(0.2)\n"
        "    print('dropped', flush=True)\n"
        "    os.kill(os.getpid(), signal.SIGTERM); time.sleep(5)\n"
        "    print('still here')\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["unwinding", "dropped"], (done.stdout, done.stderr[-2000:])
    assert done.returncode == -signal.SIGTERM
    assert done.stderr == ""
