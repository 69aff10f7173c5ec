"""Atomic output writing: no partial files, no silent overwrite, input never the output."""

import errno
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from bumpkit.errors import OutputError
from bumpkit.io import outputs
from bumpkit.io.outputs import atomic_output, write_bytes_atomic


def test_refuses_existing_without_force(tmp_path):
    out = tmp_path / "a.bin"
    out.write_bytes(b"old")
    with pytest.raises(OutputError, match="pass force=True"):
        write_bytes_atomic(out, b"new")
    assert out.read_bytes() == b"old"
    write_bytes_atomic(out, b"new", force=True)
    assert out.read_bytes() == b"new"


def test_refuses_input_as_output(tmp_path):
    src = tmp_path / "in.png"
    src.write_bytes(b"x")
    with pytest.raises(OutputError, match="input"):
        write_bytes_atomic(src, b"y", force=True, inputs=[src])
    assert src.read_bytes() == b"x"


def test_missing_directory(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_bytes_atomic(tmp_path / "nope" / "a.bin", b"x")


def test_failure_leaves_nothing(tmp_path):
    out = tmp_path / "a.bin"
    with pytest.raises(RuntimeError):
        with atomic_output(out) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_output_gets_ordinary_permissions(tmp_path):
    umask = os.umask(0o022)
    try:
        out = write_bytes_atomic(tmp_path / "a.bin", b"x")
    finally:
        os.umask(umask)
    assert (out.stat().st_mode & 0o777) == 0o644


# --------------------------------------------------------------------------- concurrency


def _race_writer(path, payload, barrier, results):
    barrier.wait()
    try:
        write_bytes_atomic(path, payload)
        results.append(("won", payload))
    except OutputError as exc:
        results.append(("lost", str(exc)))


def test_two_threads_racing_for_a_new_path_exactly_one_wins(tmp_path):
    """Never replace without force holds under concurrency: an exists() check followed
    by os.replace lets both writers 'succeed', one silently replacing the other."""
    for i in range(200):
        out = tmp_path / f"r{i}.bin"
        barrier, results = threading.Barrier(2), []
        threads = [threading.Thread(target=_race_writer, args=(out, bytes([k]) * 1000, barrier, results))
                   for k in (1, 2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        won = [r for r in results if r[0] == "won"]
        lost = [r for r in results if r[0] == "lost"]
        assert len(won) == 1 and len(lost) == 1, results
        assert "exists" in lost[0][1]
        assert out.read_bytes() == won[0][1]  # the winner's bytes, never replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"r{i}.bin" for i in range(200))


def _process_writer(path, k, barrier, queue):
    barrier.wait()
    try:
        write_bytes_atomic(path, bytes([k]) * 100_000)
        queue.put(("won", k))
    except OutputError:
        queue.put(("lost", k))


def test_two_processes_racing_for_a_new_path_exactly_one_wins(tmp_path):
    ctx = multiprocessing.get_context("fork")
    for i in range(25):
        out = tmp_path / f"p{i}.bin"
        barrier, queue = ctx.Barrier(2), ctx.Queue()
        procs = [ctx.Process(target=_process_writer, args=(out, k, barrier, queue)) for k in (1, 2)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(30)
        results = sorted(queue.get(timeout=5) for _ in procs)
        assert [r[0] for r in results] == ["lost", "won"], results
        assert out.read_bytes() == bytes([results[1][1]]) * 100_000
    assert all(not p.name.startswith(".") for p in tmp_path.iterdir())


def test_force_still_replaces(tmp_path):
    out = tmp_path / "a.bin"
    write_bytes_atomic(out, b"1")
    write_bytes_atomic(out, b"2", force=True)
    assert out.read_bytes() == b"2"


def test_target_appearing_during_the_write_is_not_replaced(tmp_path):
    out = tmp_path / "a.bin"
    with pytest.raises(OutputError, match="exists"):
        with atomic_output(out) as tmp:
            tmp.write_bytes(b"ours")
            out.write_bytes(b"theirs")
    assert out.read_bytes() == b"theirs"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


def test_publish_falls_back_to_a_hard_link_without_renameat2(tmp_path, monkeypatch):
    monkeypatch.setattr(outputs, "_renameat2", None)
    out = tmp_path / "a.bin"
    write_bytes_atomic(out, b"1")
    with pytest.raises(OutputError, match="exists"):
        write_bytes_atomic(out, b"2")
    assert out.read_bytes() == b"1"
    assert [p.name for p in tmp_path.iterdir()] == ["a.bin"]


@pytest.mark.parametrize("target", ["missing", "file"])
def test_a_dangling_or_live_symlink_at_the_output_counts_as_existing(tmp_path, target):
    link = tmp_path / "out.bin"
    dest = tmp_path / "elsewhere.bin"
    if target == "file":
        dest.write_bytes(b"keep")
    link.symlink_to(dest)
    with pytest.raises(OutputError, match="exists"):
        write_bytes_atomic(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(dest)
    assert (dest.read_bytes() == b"keep") if target == "file" else not dest.exists()
    write_bytes_atomic(link, b"new", force=True)  # force replaces the link itself
    assert not link.is_symlink() and link.read_bytes() == b"new"
    assert (dest.read_bytes() == b"keep") if target == "file" else not dest.exists()


# --------------------------------------------------------------------------- leftovers

_KILLED_WRITER = """
import os, signal, sys
from bumpkit.io.outputs import atomic_output
with atomic_output(sys.argv[1]) as tmp:
    with open(tmp, "wb") as fh:
        fh.write(b"x" * 1_000_000)
        fh.flush()
        os.kill(os.getpid(), signal.SIGKILL)
"""


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".bumpkit-"))


def test_temporaries_of_a_killed_writer_are_removed_by_the_next_write(tmp_path):
    proc = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(tmp_path / "a.bin")])
    assert proc.returncode == -signal.SIGKILL
    assert len(_leftovers(tmp_path)) == 1 and not (tmp_path / "a.bin").exists()
    other = tmp_path / "not-ours.tmp"
    other.write_bytes(b"someone else's")
    write_bytes_atomic(tmp_path / "b.bin", b"y")
    assert _leftovers(tmp_path) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.bin", "not-ours.tmp"]


def test_temporaries_of_live_writers_are_kept_and_old_ones_removed(tmp_path):
    host = outputs._HOST
    live = tmp_path / f".bumpkit-{host}-{os.getpid()}-0123456789ab.a.png"
    parent = tmp_path / f".bumpkit-{host}-{os.getppid()}-0123456789ab.b.png"
    foreign_new = tmp_path / ".bumpkit-deadbeef-1-0123456789ab.c.png"  # another host: pid unknown
    foreign_old = tmp_path / ".bumpkit-deadbeef-1-ba9876543210.d.png"
    for p in (live, parent, foreign_new, foreign_old):
        p.write_bytes(b"t")
    old = time.time() - outputs.STALE_AGE_S - 60
    os.utime(foreign_old, (old, old))
    removed = outputs.remove_stale_temporaries(tmp_path)
    assert removed == [foreign_old]
    assert live.exists() and parent.exists() and foreign_new.exists()


# --------------------------------------------------------------------------- write failures

def test_disk_full_while_writing_is_an_output_error_and_leaves_nothing(tmp_path, monkeypatch):
    import numpy as np

    from bumpkit.io import images
    from bumpkit.io.images import write_image


    def full(fh, *a, **k):
        fh.write(b"\x89PNG")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(images, "write_png", full)  # the encoder images.py writes with
    with pytest.raises(OutputError, match="No space left"):
        write_image(tmp_path / "a.png", np.zeros((1024, 1024, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def _mount_tmpfs(path, options):
    if os.geteuid() != 0:
        return False
    path.mkdir()
    return subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                          capture_output=True).returncode == 0


@pytest.fixture
def tiny_tmpfs(tmp_path):
    mnt = tmp_path / "mnt"
    if not _mount_tmpfs(mnt, "size=64k"):
        pytest.skip("mounting a tmpfs needs root")
    yield mnt
    subprocess.run(["umount", str(mnt)], check=True)


@pytest.mark.parametrize("suffix", [".png", ".exr", ".bin"])
def test_a_real_full_disk_is_an_output_error_and_leaves_nothing(tiny_tmpfs, suffix):
    import numpy as np

    from bumpkit.io.images import write_image

    rng = np.random.default_rng(0)
    with pytest.raises(OutputError, match="No space left|cannot write"):
        if suffix == ".bin":
            write_bytes_atomic(tiny_tmpfs / "a.bin", rng.bytes(1 << 20))
        elif suffix == ".png":
            write_image(tiny_tmpfs / "a.png", rng.integers(0, 256, (1024, 1024, 3), dtype=np.uint8))
        else:
            write_image(tiny_tmpfs / "a.exr", rng.random((512, 512, 3), dtype=np.float32))
    assert list(tiny_tmpfs.iterdir()) == []


def test_unwritable_output_folder_is_an_output_error(tmp_path, monkeypatch):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        if os.geteuid() == 0:  # root ignores the mode: make the create itself fail
            real_open = os.open

            def deny(path, *a, **k):
                if str(path).startswith(str(folder)):
                    raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
                return real_open(path, *a, **k)

            monkeypatch.setattr(os, "open", deny)
        with pytest.raises(OutputError, match="not writable|cannot create"):
            write_bytes_atomic(folder / "a.bin", b"x")
    finally:
        folder.chmod(0o755)
    assert list(folder.iterdir()) == []


# --------------------------------------------------------------------------- signals in the CLI

_SLOW_CLI_WRITE = """
import sys, time
from bumpkit import cli
from bumpkit.io import images

def slow(fh, *a, **k):
    fh.write(b"\\x89PNG partial")
    fh.flush()
    print("ready", flush=True)
    time.sleep(60)

images.write_png = slow
sys.exit(cli.main(["normals", sys.argv[1], "-o", sys.argv[2]]))
"""


@pytest.mark.parametrize("sig, status, word", [(signal.SIGTERM, 143, "terminated"),
                                               (signal.SIGHUP, 129, "hung up"),
                                               (signal.SIGINT, 130, "interrupted")])
@pytest.mark.slow
def test_cli_signal_mid_write_exits_cleanly_and_leaves_nothing(tmp_path, sig, status, word):
    import numpy as np

    from bumpkit.io.images import write_image

    src = tmp_path / "in" / "h.png"
    src.parent.mkdir()
    write_image(src, np.random.default_rng(0).integers(0, 256, (1024, 1024), dtype=np.uint8))
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    # SIGINT as a terminal's Ctrl-C delivers it: a child of a background job starts with it
    # ignored, and Python then leaves it ignored
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_CLI_WRITE, str(src), str(out_dir / "n.png")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert proc.stdout.readline().strip() == "ready"
        assert len(_leftovers(out_dir)) == 1  # the temporary file is there, mid-write
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == status, err
    assert err.strip().splitlines() == [f"bumpkit: {word}"]
    assert list(out_dir.iterdir()) == []


def test_an_output_set_is_published_whole_with_the_folders_it_needs(tmp_path):
    with outputs.OutputSet() as out:
        out.stage(tmp_path / "a.txt").write_bytes(b"a")
        out.stage(tmp_path / "new" / "deeper" / "b.txt").write_bytes(b"b")
        assert sorted(os.listdir(tmp_path))[0].startswith(".bumpkit-")  # nothing published yet
        assert not (tmp_path / "a.txt").exists()
    assert (tmp_path / "a.txt").read_bytes() == b"a"
    assert (tmp_path / "new" / "deeper" / "b.txt").read_bytes() == b"b"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "new"]


def test_an_output_set_that_cannot_finish_takes_back_what_it_published(tmp_path):
    """The second target came into existence after the check: the first, already moved, is
    removed again, and so is the folder made for it."""
    with pytest.raises(OutputError, match="z.txt: output exists"):
        with outputs.OutputSet() as out:
            out.stage(tmp_path / "a" / "first.txt").write_bytes(b"1")
            out.stage(tmp_path / "z.txt").write_bytes(b"2")
            (tmp_path / "z.txt").write_bytes(b"someone else's")
    assert sorted(os.listdir(tmp_path)) == ["z.txt"] and (tmp_path / "z.txt").read_bytes() == b"someone else's"


def test_a_forced_output_set_that_fails_puts_back_what_it_replaced(tmp_path):
    (tmp_path / "a.txt").write_bytes(b"old")
    with pytest.raises(OutputError, match="is a directory"):
        with outputs.OutputSet(force=True) as out:
            out.stage(tmp_path / "a.txt").write_bytes(b"new")
            out.stage(tmp_path / "z.txt").write_bytes(b"2")
            (tmp_path / "z.txt").mkdir()
    assert (tmp_path / "a.txt").read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "z.txt"]


def test_an_interrupted_output_set_leaves_nothing(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with outputs.OutputSet() as out:
            out.stage(tmp_path / "sub" / "a.txt").write_bytes(b"a")
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == []


def test_the_staging_folder_of_a_killed_writer_is_removed(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".bumpkit-{outputs._HOST}-{int(dead.stdout)}-0123456789ab.stage"
    (stale / "maps").mkdir(parents=True)
    (stale / "maps" / "normal.png").write_bytes(b"x")
    write_bytes_atomic(tmp_path / "next.bin", b"1")
    assert os.listdir(tmp_path) == ["next.bin"]
