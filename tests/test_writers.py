"""Writers that cannot destroy a file (issue 14 §2).

A full disk is simulated with ``RLIMIT_FSIZE`` in a child process: every write past the limit
fails with ``EFBIG``, as a full disk fails with ``ENOSPC``, part-way through the file.
"""
from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from animlib import _atomic, data
from animlib.io import bvh
from animlib.motion import Motion
from animlib.skeleton import Pose, Skeleton

LIMITED_WRITE = textwrap.dedent("""
    import resource, signal, sys
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails with EFBIG
    limit = int(sys.argv[3])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    from animlib.io import bvh
    motion = bvh.load(sys.argv[1])
    try:
        bvh.save(motion, sys.argv[2])
    except OSError as e:
        print("failed:", e.errno)
        sys.exit(3)
    print("saved")
""")


def _limited_save(src, dst, limit):
    return subprocess.run([sys.executable, "-c", LIMITED_WRITE, str(src), str(dst), str(limit)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(not hasattr(os, "fork") or sys.platform == "win32", reason="POSIX rlimits")
def test_bvh_save_on_a_full_disk_keeps_the_old_file(tmp_path):
    old = data.path("bvh/02_03.bvh").read_bytes()            # 134 655 bytes
    target = tmp_path / "take.bvh"
    target.write_bytes(old)
    # 02_01 is longer: its text does not fit in 50 000 bytes, so the write fails part-way
    res = _limited_save(data.path("bvh/02_01.bvh"), target, 50_000)
    assert res.returncode == 3, res.stdout + res.stderr
    assert target.read_bytes() == old, "the existing take was damaged by a failed save"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["take.bvh"], "a temporary file was left"


def test_atomic_write_failure_leaves_old_bytes_and_no_temporary(tmp_path, monkeypatch):
    target = tmp_path / "f.txt"
    target.write_text("old contents")
    real_fsync = os.fsync

    def full_disk(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space"):
        _atomic.write_text(target, "new contents that will not make it")
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert target.read_text() == "old contents"
    assert [p.name for p in tmp_path.iterdir()] == ["f.txt"]
    _atomic.write_text(target, "new")
    assert target.read_text() == "new"


def test_atomic_write_replaces_a_link_instead_of_writing_through_it(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    folder = tmp_path / "out"
    folder.mkdir()
    link = folder / "page.html"
    link.symlink_to(outside)
    _atomic.write_text(link, "page")
    assert outside.read_text() == "precious"
    assert not link.is_symlink() and link.read_text() == "page"


def _chain(n: int) -> Motion:
    names = [f"j{i}" for i in range(n)]
    parents = np.arange(-1, n - 1)
    t = np.zeros((n, 3))
    t[1:, 1] = 0.01
    sk = Skeleton(names, parents, Pose.identity(n).replace(translation=t))
    rot = np.tile([1.0, 0, 0, 0], (2, n, 1))
    rot[1, :, 0], rot[1, :, 3] = np.cos(0.001), np.sin(0.001)
    pose = Pose(np.ones((2, n, 3)), rot, np.broadcast_to(t, (2, n, 3)).copy())
    return Motion(sk, pose, 1 / 30)


def test_bvh_save_deep_chain_round_trips(tmp_path):
    m = _chain(5000)                                          # recursion failed at ~1 000
    path = tmp_path / "deep.bvh"
    bvh.save(m, path)
    back = bvh.load(path)
    assert back.skeleton.n_joints == 5000
    assert list(back.skeleton.names) == list(m.skeleton.names)
    np.testing.assert_array_equal(back.skeleton.parents, m.skeleton.parents)
    np.testing.assert_allclose(back.pose.rotation[1, -1], m.pose.rotation[1, -1], atol=1e-6)


@pytest.mark.parametrize("bad", ["Bip01 L Thigh", "arm{", "leg}", "tab\tname", "new\nline"])
def test_bvh_save_refuses_names_it_could_not_read_back(tmp_path, bad):
    m = _chain(3)
    names = list(m.skeleton.names)
    names[1] = bad
    sk = Skeleton(names, m.skeleton.parents, m.skeleton.bind)
    target = tmp_path / "named.bvh"
    with pytest.raises(ValueError, match=r"names\[1\]"):
        bvh.save(Motion(sk, m.pose, m.frame_time), target)
    assert not target.exists()


# --------------------------------------------------------------------------- student copies

def _lessons(folder):
    import nbformat
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

    folder.mkdir(parents=True, exist_ok=True)
    nb = new_notebook(cells=[
        new_markdown_cell("# Lesson"),
        new_code_cell("def f():\n    # BEGIN SOLUTION\n    return 42\n    # END SOLUTION"),
        new_code_cell("check.expect(check.mul(f))"),
    ])
    nbformat.write(nb, folder / "01_a.ipynb")
    return folder


def test_student_copies_never_write_into_or_through_the_lessons(tmp_path):
    from animlib.lessons.student import write_student_copies

    src = _lessons(tmp_path / "lessons")
    teacher = (src / "01_a.ipynb").read_bytes()
    with pytest.raises(ValueError, match="dest_dir: .* inside the source folder"):
        write_student_copies(src, src / "student")
    dest = tmp_path / "student"
    dest.mkdir()
    (dest / "01_a.ipynb").symlink_to(src / "01_a.ipynb")       # a link onto the teacher's file
    with pytest.raises(ValueError, match="01_a.ipynb"):
        write_student_copies(src, dest)
    assert (src / "01_a.ipynb").read_bytes() == teacher
    (dest / "01_a.ipynb").unlink()
    os.link(src / "01_a.ipynb", dest / "01_a.ipynb")            # a hard link of it
    with pytest.raises(ValueError, match="hard link"):
        write_student_copies(src, dest)
    assert (src / "01_a.ipynb").read_bytes() == teacher
    (dest / "01_a.ipynb").unlink()
    linked = tmp_path / "elsewhere"
    linked.mkdir()
    (dest / "sub").symlink_to(linked)
    written = write_student_copies(src, dest)
    assert [p.name for p, _ in written] == ["01_a.ipynb"]
    assert b"return 42" not in (dest / "01_a.ipynb").read_bytes()
    assert (src / "01_a.ipynb").read_bytes() == teacher


@pytest.mark.parametrize("marker", ["#\u00a0BEGIN SOLUTION", "# BEGIN\u00a0SOLUTION",
                                    "# BEGIN\tSOLUTION", "#\tBEGIN  SOLUTION"])
def test_student_copies_recognise_marker_variants(marker):
    from animlib.lessons.student import strip_source

    end = marker.replace("BEGIN", "END")
    out, n = strip_source(f"def f():\n    {marker}\n    return 42\n    {end}", "cell X")
    assert n == 1 and "return 42" not in out


def test_a_lesson_with_checks_but_no_solution_block_fails_loudly(tmp_path, capsys):
    import nbformat

    from animlib.lessons import student

    src = _lessons(tmp_path / "lessons")
    nb = nbformat.read(src / "01_a.ipynb", as_version=4)
    nb.cells[1].source = "def f():\n    # BEGIN SOLUTlON\n    return 42\n"   # a typo: no marker
    nbformat.write(nb, src / "01_a.ipynb")
    assert student.main([str(src), str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "01_a.ipynb" in err and "no solution block" in err
    assert not (tmp_path / "out" / "01_a.ipynb").exists()


# --------------------------------------------------------------------------- the site

def test_site_refuses_its_source_and_links_out_of_its_folder(tmp_path):
    from animlib.lessons import site

    src = _lessons(tmp_path / "lessons")
    teacher = (src / "01_a.ipynb").read_bytes()
    for bad in (src, src / "site"):
        with pytest.raises(ValueError, match="dst: .* source folder"):
            site.build_site(src, bad, execute=False)
    assert (src / "01_a.ipynb").read_bytes() == teacher and not (src / "site").exists()
    outside = tmp_path / "precious.html"
    outside.write_text("keep me")
    dst = tmp_path / "site"
    dst.mkdir()
    (dst / "01_a.html").symlink_to(outside)
    with pytest.raises(ValueError, match="01_a.html"):
        site.build_site(src, dst, execute=False)
    assert outside.read_text() == "keep me"
    (dst / "01_a.html").unlink()
    report = site.build_site(src, dst, execute=False)
    assert (dst / report.pages["01_a.ipynb"]).is_file()
    assert site.main([str(src), str(src), "--no-execute"]) != 0
