"""Finding the submissions in what an instructor hands the grader.

`locate(paths)` turns command-line paths into submissions, each a name and a directory shaped like
`assignments/` (``slam/action_model.py`` …), which `mbot_lab.components.stub_path` reads. A path
may be:

- a directory shaped like `assignments/`, or one that contains `assignments/` (a checkout);
- a directory of the component files side by side (``action_model.py``, ``astar.py`` …, as
  Gradescope keeps a drag-and-drop upload): every component's file name is unique, so they are laid
  out in the shape of `assignments/` in the scratch directory;
- a ``.zip`` / ``.tar.gz`` / ``.tgz`` of any of these, extracted safely into the scratch directory
  (no absolute paths, no ``..``, no links, no devices, at most `MAX_FILES` files and `MAX_BYTES`
  bytes); a bad archive inside a batch is a submission with an `error`, not the end of the batch;
- a Gradescope export folder (``submission_metadata.yml`` beside ``submission_<id>/`` folders): each
  folder listed is a submission, named after its submitters;
- a folder of any of these: a batch, a submission per entry.

A folder that wraps a single folder (``alice.zip`` holding ``alice/assignments/…``) is looked
through. Names are file-safe and unique within a batch (``alice``, ``alice-2``).
"""

from __future__ import annotations

import re
import shutil
import stat
import tarfile
import tempfile
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path, PurePosixPath
from typing import Iterable

from mbot_lab.components import component_names, reference_module
from mbot_lab.errors import MbotLabError

__all__ = ["Submission", "SubmissionError", "locate", "extract_archive", "read_gradescope_metadata",
           "reference_submission", "MAX_FILES", "MAX_BYTES"]

MAX_FILES = 2000                 # a submission is ~20 Python files; a class's export is a batch
MAX_BYTES = 200 * 2**20          # extracted bytes of one archive
METADATA = "submission_metadata.yml"
ARCHIVE_SUFFIXES = (".zip", ".tar.gz", ".tgz", ".tar")
_WRAPPER_DEPTH = 4               # folders looked through to find a submission
_IGNORED = ("__MACOSX", "__pycache__")
_RESERVED = ("scores", "summary")          # a batch's own files: scores.csv, summary.json


class SubmissionError(MbotLabError):
    """A path that holds no submission, or an archive that cannot be extracted safely."""


@dataclass(frozen=True)
class Submission:
    """One student's work.

    Args:
        name: file-safe and unique within the batch (``Jane_Doe``, ``alice``).
        directory: shaped like `assignments/` (or containing it); None when `error` is set.
        error: why it cannot be graded (an unreadable archive), one sentence.
        source: the path it came from (the archive, the export's folder; None: `directory`).
    """

    name: str
    directory: Path | None
    error: str | None = None
    source: Path | None = field(default=None, compare=False)

    @property
    def origin(self) -> str:
        """Where the submission came from, for the result: its source, else its directory."""
        return str(self.source or self.directory)


def locate(paths: Iterable[str | Path], *, scratch: str | Path | None = None) -> list[Submission]:
    """The submissions in `paths` (see the module docstring), in the order given, a batch sorted.

    Args:
        scratch: where archives are extracted and flat uploads laid out (default: a new
            temporary directory, which the caller may remove when grading is done).

    Raises:
        SubmissionError: a path that does not exist, a file that is not an archive, a folder with no
            submission in it, a single archive that cannot be extracted.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise SubmissionError("no submission given")
    scratch = Path(scratch) if scratch is not None else Path(tempfile.mkdtemp(prefix="mbot-lab-"))
    found: list[Submission] = []
    for path in paths:
        if not path.exists():
            raise SubmissionError(f"{path}: no such file or directory")
        found += _expand(path, _name_of(path), scratch, batch=True, depth=0,
                         strict=len(paths) == 1, source=path)
    return _unique(found)


def reference_submission(directory: str | Path) -> Path:
    """A submission made of the reference: every component's module `mbot_lab/<component>.py`
    copied to `directory/<component>.py` (what scores full marks)."""
    directory = Path(directory)
    for name in component_names():
        target = (directory / Path(*name.split("."))).with_suffix(".py")
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(reference_module(name).__file__, target)
    return directory


# -- what a path holds ---------------------------------------------------------------------------


def _expand(path: Path, name: str, scratch: Path, *, batch: bool, depth: int,
            source: Path, strict: bool = False, extracted: bool = False) -> list[Submission]:
    """The submissions at `path`; `batch`: it may hold several; `source`: what the user named
    (the archive, the folder); `strict`: a bad archive raises; `extracted`: `path` is where an
    archive was extracted (a single folder in it is a wrapper)."""
    if path.is_file():
        if not _is_archive(path):
            raise SubmissionError(f"{path}: not a directory or a .zip / .tar.gz archive")
        try:
            directory = extract_archive(path, _fresh(scratch, name))
        except SubmissionError as exc:
            if strict:
                raise
            return [Submission(name, None, str(exc), source)]
        return _expand(directory, name, scratch, batch=batch, depth=depth + 1, source=source,
                       extracted=True)
    if batch and (path / METADATA).is_file():
        return _gradescope_export(path, scratch)
    if _is_shaped(path):
        return [Submission(name, path, source=source)]
    if _flat_files(path):
        return [Submission(name, _lay_out(path, _fresh(scratch, name)), source=source)]
    members = _members(path)
    if len(members) == 1 and depth < _WRAPPER_DEPTH and _wraps(members[0], batch, extracted):
        return _expand(members[0], name, scratch, batch=batch, depth=depth + 1, source=source)
    if batch and members:
        found = []
        for member in members:
            found += _expand(member, _name_of(member), scratch, batch=False, depth=1,
                             source=member)
        return found
    if not batch:
        return [Submission(name, path, source=source)]   # graded as it is: its files are missing
    raise SubmissionError(f"{path}: no submission here (expected files such as "
                          f"slam/action_model.py, a folder assignments/, or archives of them)")


def _wraps(member: Path, batch: bool, extracted: bool) -> bool:
    """Whether the only entry of a folder is a wrapper around what the folder holds, not a batch of
    one: a folder, unless it holds a submission itself where a batch may be (an archive's content
    excepted); an archive, where no batch may be (a student's upload of a .zip)."""
    if member.is_dir():
        return extracted or not (batch and _holds_submission(member))
    return not batch


def _holds_submission(directory: Path) -> bool:
    return _is_shaped(directory) or bool(_flat_files(directory))


def _is_shaped(directory: Path) -> bool:
    """Shaped like `assignments/`: some component's file at its path, or an `assignments/` folder."""
    if (directory / "assignments").is_dir():
        return True
    return any((directory / Path(*n.split("."))).with_suffix(".py").is_file()
               for n in component_names())


def _flat_files(directory: Path) -> dict[str, Path]:
    """{component: file} of component files lying side by side (``action_model.py``)."""
    by_file = {n.rsplit(".", 1)[-1] + ".py": n for n in component_names()}
    return {by_file[p.name]: p for p in directory.iterdir() if p.is_file() and p.name in by_file}


def _lay_out(directory: Path, target: Path) -> Path:
    for name, source in _flat_files(directory).items():
        destination = (target / Path(*name.split("."))).with_suffix(".py")
        destination.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(source, destination)
    return target


def _members(directory: Path) -> list[Path]:
    """The folders and archives in a folder, hidden ones and macOS metadata left out."""
    return sorted(p for p in directory.iterdir()
                  if not p.name.startswith(".") and p.name not in _IGNORED
                  and (p.is_dir() or (p.is_file() and _is_archive(p))))


def _is_archive(path: Path) -> bool:
    return path.name.lower().endswith(ARCHIVE_SUFFIXES)


def _name_of(path: Path) -> str:
    name = path.name
    for suffix in ARCHIVE_SUFFIXES:
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
            break
    return _safe(name if name not in ("", ".") else path.resolve().name)


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._-") or "submission"


def _unique(found: list[Submission]) -> list[Submission]:
    seen: dict[str, int] = {name: 1 for name in _RESERVED}
    out = []
    for submission in found:
        count = seen[submission.name] = seen.get(submission.name, 0) + 1
        if count > 1:
            submission = replace(submission, name=f"{submission.name}-{count}")
        out.append(submission)
    return out


def _fresh(scratch: Path, name: str) -> Path:
    scratch.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f"{name}-", dir=scratch))


# -- archives ------------------------------------------------------------------------------------


def extract_archive(archive: Path, target: Path, *, max_files: int = MAX_FILES,
                    max_bytes: int = MAX_BYTES) -> Path:
    """Extract a .zip or .tar(.gz) into `target` (which must be empty), refusing anything unsafe.

    Refused, with one sentence: absolute paths, ``..`` components, links, devices, more than
    `max_files` entries, more than `max_bytes` bytes once extracted (counted as the bytes are
    written, not taken from the headers), and an archive that is not one.
    """
    target.mkdir(parents=True, exist_ok=True)
    try:
        if zipfile.is_zipfile(archive):
            _extract_zip(archive, target, max_files, max_bytes)
        elif tarfile.is_tarfile(archive):
            _extract_tar(archive, target, max_files, max_bytes)
        else:
            raise SubmissionError(f"{archive}: not a readable .zip or .tar.gz archive")
    except (zipfile.BadZipFile, tarfile.TarError, EOFError, OSError, ValueError) as exc:
        raise SubmissionError(f"{archive}: not a readable archive ({exc})") from None
    return target


def _member_path(archive: Path, target: Path, name: str) -> Path | None:
    """Where an entry goes below `target`; None for macOS metadata; an unsafe name is an error."""
    posix = PurePosixPath(name.replace("\\", "/"))
    if posix.is_absolute() or re.match(r"^[A-Za-z]:", name):
        raise SubmissionError(f"{archive}: the entry {name!r} has an absolute path")
    if ".." in posix.parts:
        raise SubmissionError(f"{archive}: the entry {name!r} leads out of the archive (..)")
    parts = [p for p in posix.parts if p not in ("", ".")]
    if not parts or parts[0] == "__MACOSX":
        return None
    return target.joinpath(*parts)


class _Budget:
    """Counts entries and bytes as they are extracted."""

    def __init__(self, archive: Path, max_files: int, max_bytes: int):
        self.archive, self.max_files, self.max_bytes = archive, max_files, max_bytes
        self.files = self.bytes = 0

    def entry(self) -> None:
        self.files += 1
        if self.files > self.max_files:
            raise SubmissionError(f"{self.archive}: more than {self.max_files} files; a submission "
                                  f"is the component files only")

    def copy(self, source, destination: Path) -> None:
        destination.parent.mkdir(parents=True, exist_ok=True)
        with open(destination, "xb") as out:
            while chunk := source.read(1 << 16):
                self.bytes += len(chunk)
                if self.bytes > self.max_bytes:
                    raise SubmissionError(f"{self.archive}: more than {self.max_bytes >> 20} MiB "
                                          f"once extracted")
                out.write(chunk)


def _extract_zip(archive: Path, target: Path, max_files: int, max_bytes: int) -> None:
    budget = _Budget(archive, max_files, max_bytes)
    with zipfile.ZipFile(archive) as zf:
        for info in zf.infolist():
            budget.entry()
            path = _member_path(archive, target, info.filename)
            mode = info.external_attr >> 16
            if stat.S_ISLNK(mode):
                raise SubmissionError(f"{archive}: the entry {info.filename!r} is a link")
            if path is None:
                continue
            if info.is_dir():
                path.mkdir(parents=True, exist_ok=True)
                continue
            with zf.open(info) as source:
                budget.copy(source, path)


def _extract_tar(archive: Path, target: Path, max_files: int, max_bytes: int) -> None:
    budget = _Budget(archive, max_files, max_bytes)
    with tarfile.open(archive) as tf:
        for member in tf:
            budget.entry()
            path = _member_path(archive, target, member.name)
            if member.issym() or member.islnk():
                raise SubmissionError(f"{archive}: the entry {member.name!r} is a link")
            if not (member.isfile() or member.isdir()):
                raise SubmissionError(f"{archive}: the entry {member.name!r} is not a file")
            if path is None:
                continue
            if member.isdir():
                path.mkdir(parents=True, exist_ok=True)
                continue
            source = tf.extractfile(member)
            budget.copy(source, path)


# -- Gradescope exports --------------------------------------------------------------------------


def _gradescope_export(folder: Path, scratch: Path) -> list[Submission]:
    metadata = read_gradescope_metadata((folder / METADATA).read_text(errors="replace"))
    found = []
    for key, submitters in metadata.items():
        member = folder / key
        if not member.is_dir():
            continue
        name = _safe("+".join(submitters)) if submitters else _safe(key)
        found += _expand(member, name, scratch, batch=False, depth=1, source=member)
    if not found:
        raise SubmissionError(f"{folder}: {METADATA} lists no submission folder that exists here")
    return found


def read_gradescope_metadata(text: str) -> dict[str, list[str]]:
    """{submission folder: submitter names} from a Gradescope export's ``submission_metadata.yml``.

    The file is YAML written by Ruby: top-level keys are the folders (``submission_123456:``), and
    below each, ``:submitters:`` is a list of ``- :name: Jane Doe`` / ``:sid:`` / ``:email:``
    mappings (a list item may sit at the indentation of its key). Only that much is read, so no
    YAML library is needed; a submitter without a name is named by ``:sid:``, then ``:email:``.
    """
    people: dict[str, list[dict[str, str]]] = {}
    current: list[dict[str, str]] | None = None
    block_indent: int | None = None
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped in ("---", "..."):
            continue
        indent = len(line) - len(line.lstrip(" "))
        if indent == 0 and stripped.endswith(":") and not stripped.startswith("-"):
            current = people[_scalar(stripped[:-1]).lstrip(":")] = []
            block_indent = None
            continue
        if current is None:
            continue
        if block_indent is None:
            if stripped == ":submitters:":
                block_indent = indent
            continue
        if indent < block_indent or (indent == block_indent and not stripped.startswith("-")):
            current, block_indent = None, None  # the end of this submission's submitters
            continue
        item = stripped.startswith("- ")
        field = re.match(r"^(?:-\s+)?:?(name|sid|email):\s*(.*)$", stripped)
        if item:
            current.append({})
        if field and current:
            current[-1][field.group(1)] = _scalar(field.group(2))
    names = {key: [s.get("name") or s.get("sid") or s.get("email") for s in entries]
             for key, entries in people.items()}
    return {key: [n for n in entry if n] for key, entry in names.items()}


def _scalar(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1].replace("''", "'") if text[0] == "'" else text[1:-1]
    return text
