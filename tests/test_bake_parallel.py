"""The per-frame pass in chunks: the same asset byte for byte on one process, a pool or a cluster."""

from __future__ import annotations

import pickle
import shutil
import warnings
from concurrent.futures import ThreadPoolExecutor

import pytest

from peopletex.bake import frame_pass
from peopletex.bake.footage import open_footage
from peopletex.bake.pipeline import BakeWarning, bake
from peopletex.sample_footage import generate, write_video
from peopletex.errors import BakeError


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    script = [("idle", 20), ("kick", 30), ("idle", 20), ("squat", 39)] * 2 + [("idle", 32)]
    fp = generate(script=script, size=(160, 120), seed=3, background="green")
    assert len(fp) == 250
    return write_video(fp, tmp_path_factory.mktemp("parallel") / "clip.mp4")


@pytest.fixture
def small_chunks(monkeypatch):
    # 250 frames in seven chunks, the last cut in three (the workers never read these: the chunks are cut here)
    monkeypatch.setattr(frame_pass, "CHUNK_FRAMES", 50)
    monkeypatch.setattr(frame_pass, "WARMUP_FRAMES", 10)


def _bake(clip, out, **kw):
    """A bake of the clip; without morph flows, found after the per-frame pass in this process
    (tests/test_join_flow.py holds them the same on any number of threads)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BakeWarning)
        return bake(clip, out, motifs=2, **{"join_flow": False, **kw})


def test_chunks_cover_the_footage_once(small_chunks):
    # a whole last chunk of three or more is cut into a half and two quarters
    assert frame_pass.chunks(200) == [(0, 50), (50, 100), (100, 150), (150, 175), (175, 187), (187, 200)]
    assert frame_pass.chunks(126) == [(0, 50), (50, 100), (100, 113), (113, 119), (119, 126)]
    assert frame_pass.chunks(124) == [(0, 50), (50, 100), (100, 124)]  # under half a chunk: kept
    assert frame_pass.chunks(100) == [(0, 50), (50, 100)]  # two chunks: kept
    assert frame_pass.chunks(51) == [(0, 50), (50, 51)]
    assert frame_pass.chunks(1) == [(0, 1)]
    for n in range(1, 400):
        parts = frame_pass.chunks(n)
        assert parts[0][0] == 0 and parts[-1][1] == n
        assert all(b > a for a, b in parts) and all(p[1] == q[0] for p, q in zip(parts, parts[1:]))


def test_the_asset_is_the_same_whatever_the_workers_or_the_executor(clip, tmp_path, small_chunks):
    one = _bake(clip, tmp_path / "one.ptex", workers=1)
    pool = _bake(clip, tmp_path / "pool.ptex", workers=2)  # a pool of two spawned processes
    with ThreadPoolExecutor(3) as ex:
        threads = _bake(clip, tmp_path / "threads.ptex", executor=ex)
    data = one.path.read_bytes()
    assert pool.path.read_bytes() == data and threads.path.read_bytes() == data
    assert one.frames == 250 and one.motifs


def test_a_dask_local_cluster_bakes_the_same_asset(clip, tmp_path, small_chunks):
    distributed = pytest.importorskip("distributed", reason="the cluster extra (peopletex[cluster]) is not installed")
    one = _bake(clip, tmp_path / "one.ptex", workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        on_cluster = _bake(clip, tmp_path / "cluster.ptex", executor=client.get_executor())
    assert on_cluster.path.read_bytes() == one.path.read_bytes()


def test_a_scene_learning_scorer_is_one_chunk(clip, small_chunks, monkeypatch):
    from peopletex.bake.matte import SegmentSettings
    from peopletex.bake.segment import make_scorer

    runs = []
    real = frame_pass.run_chunk
    monkeypatch.setattr(frame_pass, "run_chunk", lambda job, tick=None: runs.append(job.first) or real(job, tick))
    fp = open_footage(clip)
    for mode, firsts in (("mog2", [0]), ("chroma", [0, 40, 90, 140, 190, 215, 227])):  # each chunk read from 10 before
        runs.clear()
        scorer = make_scorer(mode, fp)
        scorer.prepare(fp)
        got = frame_pass.frame_pass(fp, scorer, SegmentSettings(), pad=4, pose=False, encoding="png",
                                    quality=None, picks=[], workers=1)
        assert runs == firsts and len(got.features) == len(got.frames) == 250, mode


def test_footage_sent_to_a_worker_that_cannot_reach_it_says_so(clip, tmp_path):
    copy = tmp_path / "gone.mp4"
    shutil.copy(clip, copy)
    fp = open_footage(copy)
    sent = pickle.dumps(fp.window(10, 20))
    back = pickle.loads(sent)
    assert (back.start, back.end, back.size) == (10, 20, fp.size) and len(list(back)) == 10
    copy.unlink()
    with pytest.raises(BakeError, match="workers must reach the same path"):
        pickle.loads(sent)


def test_bad_worker_counts_are_refused(clip, tmp_path):
    for bad in (0, -2, 1.5, True):
        with pytest.raises(BakeError, match="--workers"):
            _bake(clip, tmp_path / "x.ptex", workers=bad)


def test_many_clips_bake_into_a_folder_and_a_bad_one_fails_alone(clip, tmp_path, capsys):
    from peopletex import cli

    a, b = tmp_path / "ada.mp4", tmp_path / "ben.mp4"
    shutil.copy(clip, a)
    shutil.copy(clip, b)
    bad = tmp_path / "broken.mp4"
    bad.write_bytes(b"not a video")
    rc = cli.main(["bake", str(a), str(bad), str(b), "-o", str(tmp_path / "out"), "--motifs", "2", "--no-join-flow", "-q"])
    err = capsys.readouterr().err
    assert rc == 2
    assert f"{bad}: cannot open" in err and "1 of 3 clips failed" in err
    single = _bake(clip, tmp_path / "single.ptex")
    for name in ("ada", "ben"):
        assert (tmp_path / "out" / f"{name}.ptex").read_bytes() == single.path.read_bytes()
    assert not (tmp_path / "out" / "broken.ptex").exists()


def test_two_clips_that_would_write_one_asset_are_refused_before_any_work(clip, tmp_path, capsys):
    from peopletex import cli

    for sub in ("x", "y"):
        (tmp_path / sub).mkdir()
        shutil.copy(clip, tmp_path / sub / "take.mp4")
    rc = cli.main(["bake", str(tmp_path / "x" / "take.mp4"), str(tmp_path / "y" / "take.mp4"),
                   "-o", str(tmp_path / "out"), "-q"])
    assert rc == 2 and "would both write" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
    target = tmp_path / "file.ptex"
    target.write_bytes(b"")
    rc = cli.main(["bake", str(clip), str(clip), "-o", str(target), "-q"])
    assert rc == 2 and "is a file" in capsys.readouterr().err


def test_pool_workers_leave_ctrl_c_to_the_bake():
    import signal

    with frame_pass.process_pool(1) as pool:
        assert pool.submit(signal.getsignal, signal.SIGINT).result() == signal.SIG_IGN


def test_a_main_module_read_from_stdin_bakes_in_this_process(clip, tmp_path, small_chunks, monkeypatch):
    import sys
    import types

    one = _bake(clip, tmp_path / "one.ptex", workers=1)
    fake = types.ModuleType("__main__")
    fake.__file__ = "<stdin>"  # what `python - < script.py` leaves: nothing a worker could import again
    monkeypatch.setitem(sys.modules, "__main__", fake)
    runs = []
    real = frame_pass.run_chunk
    monkeypatch.setattr(frame_pass, "run_chunk", lambda job, tick=None: runs.append(job.first) or real(job, tick))
    again = _bake(clip, tmp_path / "stdin.ptex", workers=2)
    assert again.path.read_bytes() == one.path.read_bytes() and len(runs) == 7  # all seven here, none spawned


def test_where_no_process_pool_can_be_made_the_bake_runs_in_this_process(clip, tmp_path, small_chunks,
                                                                          monkeypatch):
    one = _bake(clip, tmp_path / "one.ptex", workers=1)

    def no_pool(workers):
        raise PermissionError(13, "no /dev/shm for the pool's locks")

    monkeypatch.setattr(frame_pass, "process_pool", no_pool)
    again = _bake(clip, tmp_path / "again.ptex", workers=2)
    assert again.path.read_bytes() == one.path.read_bytes()


def test_an_output_with_a_trailing_slash_is_a_folder_even_for_one_clip(clip, tmp_path, capsys):
    from peopletex import cli

    out = tmp_path / "assets"
    rc = cli.main(["bake", str(clip), "-o", f"{out}/", "--motifs", "2", "-q"])
    assert rc == 0, capsys.readouterr().err
    assert out.is_dir() and (out / f"{clip.stem}.ptex").is_file()
    afile = tmp_path / "afile"
    afile.write_bytes(b"keep me")
    for output in (f"{afile}/", f"{afile}/x.ptex"):
        rc = cli.main(["bake", str(clip), "-o", output, "-q"])
        err = capsys.readouterr().err
        assert rc == 2 and "is a file, not a folder" in err and len(err.strip().splitlines()) == 1, err
    assert afile.read_bytes() == b"keep me"


def test_more_workers_than_cores_start_one_a_core_and_say_so(clip, tmp_path, small_chunks, monkeypatch):
    started = []
    real = frame_pass.process_pool
    monkeypatch.setattr(frame_pass, "process_pool", lambda n: started.append(n) or real(n))
    got = _bake(clip, tmp_path / "many.ptex", workers=100_000)
    cores = frame_pass.default_workers()
    assert started == [cores]  # seven chunks: a pool of one worker a core, not 100,000 (nor seven)
    assert any("--workers 100000" in w and "one a core" in w for w in got.warnings), got.warnings
    assert got.path.read_bytes() == _bake(clip, tmp_path / "one.ptex", workers=1).path.read_bytes()
    assert frame_pass.local_workers(None) == cores and frame_pass.local_workers(1) == 1
