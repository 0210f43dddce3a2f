"""Finding submissions: directories, archives (extracted safely), Gradescope exports, batches."""

from __future__ import annotations

import io
import tarfile
import zipfile
from pathlib import Path

import pytest
from hypothesis import given, strategies as st

from grader.submission import (Submission, SubmissionError, extract_archive, locate,
                               read_gradescope_metadata)

METADATA = """\
---
:submission_1001:
  :submitters:
  - :name: Jane Doe
    :sid: '12345'
    :email: jane@umich.edu
  :created_at: 2024-02-01 10:00:00.000000000 -05:00
  :score: 10.0
  :results:
    :tests:
    - :name: not a submitter
submission_1002:
  :submitters:
    - :name: "Li, Wei"
      :sid: '777'
    - :name: Ana O'Neil
  :status: processed
submission_1003:
  :submitters:
  - :sid: '999'
"""


def _shaped(root: Path, *files: str) -> Path:
    for name in files or ("slam/action_model.py",):
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("def sample_action(*a):\n    raise NotImplementedError\n")
    return root


def _zip(path: Path, entries: dict[str, bytes], *, link: str | None = None) -> Path:
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in entries.items():
            zf.writestr(name, data)
        if link:
            info = zipfile.ZipInfo(link)
            info.external_attr = 0o120777 << 16
            zf.writestr(info, "/etc/passwd")
    return path


def test_a_directory_shaped_like_assignments_is_one_submission(tmp_path):
    root = _shaped(tmp_path / "alice")
    assert locate([root], scratch=tmp_path / "s") == [Submission("alice", root)]


def test_a_checkout_containing_assignments_is_one_submission(tmp_path):
    root = _shaped(tmp_path / "bob", "assignments/planning/astar.py", "mbot_lab/x.py")
    assert locate([root], scratch=tmp_path / "s") == [Submission("bob", root)]


def test_component_files_side_by_side_are_laid_out_like_assignments(tmp_path):
    root = tmp_path / "upload"
    root.mkdir()
    (root / "astar.py").write_text("A = 1\n")
    (root / "action_model.py").write_text("B = 2\n")
    [sub] = locate([root], scratch=tmp_path / "s")
    assert sub.name == "upload"
    assert (sub.directory / "planning" / "astar.py").read_text() == "A = 1\n"
    assert (sub.directory / "slam" / "action_model.py").read_text() == "B = 2\n"


def test_a_zip_of_a_wrapped_checkout_is_looked_through(tmp_path):
    archive = _zip(tmp_path / "carol.zip", {"carol-botlab/assignments/slam/mapping.py": b"x = 1\n",
                                            "__MACOSX/._junk": b"junk"})
    [sub] = locate([archive], scratch=tmp_path / "s")
    assert sub.name == "carol" and sub.error is None
    assert (sub.directory / "assignments" / "slam" / "mapping.py").read_text() == "x = 1\n"
    assert not any(p.name == "__MACOSX" for p in (tmp_path / "s").rglob("*"))


def test_an_archive_inside_a_gradescope_submission_folder_is_extracted(tmp_path):
    export = tmp_path / "export"
    (export / "submission_1").mkdir(parents=True)
    _zip(export / "submission_1" / "botlab.zip", {"slam/mapping.py": b"x = 1\n"})
    (export / "submission_metadata.yml").write_text("submission_1:\n  :submitters:\n  - :name: Al\n")
    [sub] = locate([export], scratch=tmp_path / "s")
    assert sub.name == "Al" and (sub.directory / "slam" / "mapping.py").read_text() == "x = 1\n"
    assert sub.source == export / "submission_1"


def test_a_tar_gz_is_extracted(tmp_path):
    source = _shaped(tmp_path / "src", "control/pid.py")
    archive = tmp_path / "dave.tar.gz"
    with tarfile.open(archive, "w:gz") as tf:
        tf.add(source / "control", arcname="control")
    [sub] = locate([archive], scratch=tmp_path / "s")
    assert sub.name == "dave" and (sub.directory / "control" / "pid.py").is_file()


@pytest.mark.parametrize("entry, words", [("/etc/evil.py", "absolute path"),
                                          ("../../evil.py", "leads out of the archive"),
                                          ("a/../../evil.py", "leads out of the archive"),
                                          ("C:\\evil.py", "absolute path")])
def test_unsafe_zip_entries_are_refused_in_one_sentence(tmp_path, entry, words):
    archive = _zip(tmp_path / "bad.zip", {"slam/mapping.py": b"", entry: b"boom"})
    with pytest.raises(SubmissionError, match=words) as info:
        locate([archive], scratch=tmp_path / "s")
    assert "\n" not in str(info.value) and str(archive) in str(info.value)
    assert not (tmp_path / "evil.py").exists() and not Path("/etc/evil.py").exists()


def test_links_in_archives_are_refused(tmp_path):
    archive = _zip(tmp_path / "link.zip", {"slam/mapping.py": b""}, link="slam/passwd")
    with pytest.raises(SubmissionError, match="is a link"):
        extract_archive(archive, tmp_path / "out")
    tar = tmp_path / "link.tar"
    with tarfile.open(tar, "w") as tf:
        info = tarfile.TarInfo("slam/passwd")
        info.type, info.linkname = tarfile.SYMTYPE, "/etc/passwd"
        tf.addfile(info)
    with pytest.raises(SubmissionError, match="is a link"):
        extract_archive(tar, tmp_path / "out2")


def test_a_zip_bomb_stops_at_the_byte_cap_as_the_bytes_are_written(tmp_path):
    archive = tmp_path / "bomb.zip"
    with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("slam/mapping.py", b"\0" * (8 << 20))   # 8 MiB compress to ~8 kB
    assert archive.stat().st_size < 100_000
    with pytest.raises(SubmissionError, match="more than 1 MiB once extracted"):
        extract_archive(archive, tmp_path / "out", max_bytes=1 << 20)
    written = sum(p.stat().st_size for p in (tmp_path / "out").rglob("*") if p.is_file())
    assert written <= 1 << 20


def test_too_many_files_are_refused(tmp_path):
    archive = _zip(tmp_path / "many.zip", {f"f{i}.txt": b"" for i in range(30)})
    with pytest.raises(SubmissionError, match="more than 20 files"):
        extract_archive(archive, tmp_path / "out", max_files=20)


def test_a_file_that_is_not_an_archive_is_one_sentence(tmp_path):
    fake = tmp_path / "alice.zip"
    fake.write_text("not a zip")
    with pytest.raises(SubmissionError, match="not a readable .zip or .tar.gz archive"):
        locate([fake], scratch=tmp_path / "s")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(SubmissionError, match="not a directory or a .zip"):
        locate([text])
    with pytest.raises(SubmissionError, match="no such file or directory"):
        locate([tmp_path / "missing"])


def test_a_folder_without_submissions_is_one_sentence(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(SubmissionError, match="no submission here"):
        locate([tmp_path / "empty"])


def test_a_folder_of_submissions_is_a_batch_and_a_bad_archive_in_it_is_an_error_entry(tmp_path):
    batch = tmp_path / "class"
    _shaped(batch / "alice")
    _zip(batch / "bob.zip", {"slam/mapping.py": b""})
    (batch / "carol.zip").write_bytes(b"PK\x03\x04 truncated")
    (batch / "dave").mkdir()                     # nothing in it: graded as it is (files missing)
    (batch / "README.txt").write_text("ignored")
    found = locate([batch], scratch=tmp_path / "s")
    assert [s.name for s in found] == ["alice", "bob", "carol", "dave"]
    assert found[2].directory is None and "not a readable" in found[2].error
    assert found[3].directory == batch / "dave" and found[3].error is None
    assert all(s.error is None for s in (found[0], found[1], found[3]))


def test_several_paths_are_a_batch_with_unique_names(tmp_path):
    a = _shaped(tmp_path / "x" / "alice")
    b = _shaped(tmp_path / "y" / "alice")
    bad = tmp_path / "broken.tar.gz"
    bad.write_bytes(b"\x1f\x8b garbage")
    found = locate([a, b, bad], scratch=tmp_path / "s")
    assert [s.name for s in found] == ["alice", "alice-2", "broken"]
    assert found[2].error and "\n" not in found[2].error


def test_gradescope_metadata_names_each_folder_after_its_submitters():
    assert read_gradescope_metadata(METADATA) == {
        "submission_1001": ["Jane Doe"], "submission_1002": ["Li, Wei", "Ana O'Neil"],
        "submission_1003": ["999"]}


def test_a_gradescope_export_is_a_batch_named_from_the_metadata(tmp_path):
    export = tmp_path / "assignment_42_export"
    _shaped(export / "submission_1001")
    _shaped(export / "submission_1002" / "botlab", "assignments/slam/mapping.py")
    _shaped(export / "submission_1003")
    _shaped(export / "submission_9999")          # not in the metadata: not a submission
    (export / "submission_metadata.yml").write_text(METADATA)
    archive = tmp_path / "export.zip"
    with zipfile.ZipFile(archive, "w") as zf:
        for p in export.rglob("*"):
            zf.write(p, p.relative_to(tmp_path))
    for given_path in (export, archive):
        found = locate([given_path], scratch=tmp_path / f"s-{given_path.suffix}")
        assert [s.name for s in found] == ["Jane_Doe", "Li_Wei_Ana_O_Neil", "999"]
        assert found[1].directory.name == "botlab"


@given(st.lists(st.sampled_from(["slam", "..", ".", "a", "/", "b.py", "\\"]), min_size=1,
                max_size=5))
def test_no_archive_entry_lands_outside_the_target(tmp_path_factory, parts):
    tmp = tmp_path_factory.mktemp("zip")
    name = "/".join(parts).replace("//", "/")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        zf.writestr(name if not name.endswith("/") else name + "f", b"x")
    archive = tmp / "a.zip"
    archive.write_bytes(buffer.getvalue())
    target = tmp / "deep" / "target"
    try:
        extract_archive(archive, target)
    except SubmissionError as exc:
        assert "\n" not in str(exc)
    files = [p.resolve() for p in tmp.rglob("*") if p.is_file() and p != archive]
    assert all(target.resolve() in f.parents for f in files)
