"""How the suite reads and writes files.

JSON convention (every JSON file the suite writes):
  - a finite number is a JSON number;
  - an unbounded quantity (a delay margin of a loop stable for every delay, a gamma_1 that
    was not certified, a height at which a limit is never reached) is the string "inf" (or
    "-inf");
  - a number that does not exist is null: a diverged rollout or a failed solve (and such a
    run never ends with exit 0), or a quantity the record is too short for (a note beside
    it says so);
  - NaN and Infinity literals are never written (`json.dumps(..., allow_nan=False)`).
`json_value` applies it; `read_json` reads the strings back only where a reader asks for them.

Writing: every file is written to a temporary file in the target's own folder and renamed
over the target when complete (`write_bytes`), so an interrupted or failed write leaves the
old file or nothing, never a truncated one; a symlink is written through (the link stays a
link). Outputs are checked before any work (`check_output_file`, `check_output_folder`): a
missing or unwritable folder, a folder where a file is expected, a device or FIFO, or a path
that is also an input or another output (by device and inode, `check_distinct`) is an
`InputError`. Output folders (`staged_folder`) are claimed by a lock, built aside with a
manifest of every file written, and swapped in when complete; an existing folder is replaced
only if it holds exactly what its manifest lists. A file name built from a name found in a
file goes through `safe_file_name`.

Reading (`read_json`): a size cap, UTF-8, strict JSON (no NaN/Infinity, no duplicate keys);
the field readers (`number`, `matrix`, ...) refuse strings and booleans where numbers belong.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import math
import os
import re
import shutil
import stat
import sys
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from suite.errors import InputError, WriteError
from suite.signals import deferred_sigint

# Gains, controller and vehicle files are a few kB (a designed gains file with its history is
# ~10 kB); anything above this is not one of them.
_MAX_INPUT_BYTES = 1 << 20
_UNBOUNDED = "inf"
_LOCK_MAX_BYTES = 32  # a lock holds one process id and a newline

# -- JSON ----------------------------------------------------------------------------------


def json_value(obj: Any) -> Any:
    """`obj` in the JSON convention of this module: numpy arrays and scalars to lists and
    numbers, nan to null, +/-inf to "inf"/"-inf", tuples to lists, objects with a
    `to_json_dict()` to that dict."""
    if hasattr(obj, "to_json_dict"):
        return json_value(obj.to_json_dict())
    if isinstance(obj, Mapping):
        return {str(k): json_value(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return json_value(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [json_value(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return _UNBOUNDED if x > 0 else "-" + _UNBOUNDED
        return x
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


def json_text(obj: Any) -> str:
    """`obj` as the text of a JSON file of the suite (the convention above, indented)."""
    return json.dumps(json_value(obj), indent=2, allow_nan=False) + "\n"


def number_or_unbounded(value: Any) -> float:
    """A number of the JSON convention back to float: "inf" -> inf, null -> nan."""
    if value is None:
        return math.nan
    if value in (_UNBOUNDED, "-" + _UNBOUNDED):
        return math.inf if value == _UNBOUNDED else -math.inf
    return float(value)


# -- writing ---------------------------------------------------------------------------------


def _target(path: str | os.PathLike) -> Path:
    """Where a write to `path` lands: through a symlink to its target."""
    return Path(os.path.realpath(os.fspath(path)))


def write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write `data` to `path` atomically (temporary file in the same folder, then rename);
    returns the path written. Raises WriteError with one line on any OS error (disk full,
    folder gone); no temporary file is left behind. An interrupt (SIGINT, SIGTERM, SIGHUP)
    during the write is held until the file is whole or removed (one landing inside mkstemp,
    after the file exists and before its name is known, left it behind), then raised."""
    target = _target(path)
    tmp = None
    with deferred_sigint() as held:
        try:
            fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                       suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; outputs are shared
            os.replace(tmp, target)
        except OSError as exc:
            raise WriteError(f"could not write {os.fspath(path)!r}: "
                             f"{exc.strerror or exc}") from None
        finally:
            if tmp is not None and os.path.lexists(tmp):
                with contextlib.suppress(OSError):
                    os.unlink(tmp)
    if held.count:
        raise KeyboardInterrupt
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 text atomically (see `write_bytes`)."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write `obj` as JSON atomically, in the convention of this module."""
    return write_bytes(path, json_text(obj).encode("utf-8"))


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# -- checking outputs before any work --------------------------------------------------------


def _probe_writable(option: str, folder: Path) -> None:
    """Create and delete a file in `folder`: the only test that tells a read-only mount or a
    full folder from a writable one when the process runs as root."""
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"{option}: folder {str(folder)!r} is not writable "
                         f"({exc.strerror or exc})") from None


@contextlib.contextmanager
def _path_errors(option: str, given: Path) -> Iterator[None]:
    """A path the system cannot even look at (a name over the length limit, a NUL byte) is
    one line naming the option, like every other refusal."""
    try:
        yield
    except InputError:
        raise
    except (OSError, ValueError) as exc:
        raise InputError(f"{option}: cannot use {_short(given)!r}: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None


def check_output_file(option: str, path: str | os.PathLike) -> Path:
    """Refuse an output file path that cannot be written: its folder missing, not a folder or
    not writable; the path itself a folder, a device, a FIFO or a socket; a name the system
    refuses (too long). A symlink is checked at its target. Returns the path as given."""
    given = Path(path)
    if os.fspath(path) == "":
        raise InputError(f"{option}: the path is empty")
    with _path_errors(option, given):
        target = _target(given)
        if target.exists():
            mode = os.stat(target).st_mode
            if stat.S_ISDIR(mode):
                raise InputError(f"{option}: {str(given)!r} is a folder, not a file")
            if not stat.S_ISREG(mode):
                raise InputError(f"{option}: {str(given)!r} is not a regular file (a device, "
                                 f"FIFO or socket); refusing to replace it")
        parent = target.parent
        if not parent.exists():
            raise InputError(f"{option} {str(given)!r}: folder {str(given.parent)!r} does not "
                             f"exist")
        if not parent.is_dir():
            raise InputError(f"{option} {str(given)!r}: {str(given.parent)!r} is not a folder")
    _probe_writable(f"{option} {str(given)!r}", parent)
    return given


def _short(path: str | os.PathLike) -> str:
    text = os.fspath(path)
    return text if len(text) <= 80 else text[:60] + "..." + text[-17:]


def _identity(path: str | os.PathLike) -> tuple:
    """What a path is, as a file: (device, inode) of an existing file, through symlinks (so a
    hard link, a bind-mount alias or a `dir/../` spelling is the same file); for a file not
    yet there, its folder's (device, inode) and its name."""
    text = os.fspath(path)
    try:
        st = os.stat(text)
        return ("file", st.st_dev, st.st_ino)
    except (OSError, ValueError):
        pass
    real = os.path.realpath(text)
    folder, name = os.path.split(real)
    try:
        st = os.stat(folder)
        return ("new", st.st_dev, st.st_ino, name)
    except (OSError, ValueError):
        return ("path", real)


def check_distinct(outputs: Mapping[str, str | os.PathLike | None],
                   inputs: Mapping[str, Sequence[str | os.PathLike]] = {}) -> None:
    """Refuse an output that is also an input or another output, compared by file identity
    (`_identity`: device and inode), not by how the path is spelled."""
    seen: dict[tuple, str] = {}
    for option, paths in inputs.items():
        for p in paths:
            if p:
                seen.setdefault(_identity(p), f"{option} {os.fspath(p)!r}")
    for option, p in outputs.items():
        if p is None:
            continue
        key = _identity(p)
        if key in seen:
            raise InputError(f"{option} {os.fspath(p)!r} is the same file as {seen[key]}")
        seen[key] = f"{option} {os.fspath(p)!r}"


# -- file names built from names in files ------------------------------------------------------

# A file name the suite builds from a name found in a file (a controller's, a vehicle's, a load
# case's) keeps A-Z a-z 0-9 . _ - + @ and at most this many characters; anything else is
# cleaned (below).
MAX_FILE_NAME = 200
_UNSAFE_RUN = re.compile(r"(?:[^A-Za-z0-9._+@-]|\.{2,})+")
_HASH_CHARS = 12


def safe_file_name(name: str, suffix: str = "") -> str:
    """`name` + `suffix` as one file name that stays in its folder: every run of characters
    outside A-Z a-z 0-9 . _ - + @ (a `/`, NUL, a control character, a space, any non-ASCII
    letter) and every `..` becomes one `_`, leading dots and dashes and trailing dots go, and
    the name is cut to MAX_FILE_NAME characters. A name that had to change gets `~` and 12
    hex digits of the SHA-256 of the original name before the suffix, so that two names
    that clean to the same text still give distinct files (`~` is never kept from a name);
    a name that is already clean is unchanged."""
    if not re.fullmatch(r"(\.[A-Za-z0-9]+)*", suffix):
        raise ValueError(f"not a file suffix: {suffix!r}")
    clean = _UNSAFE_RUN.sub("_", name).lstrip(".-").rstrip(".")
    room = MAX_FILE_NAME - len(suffix)
    if clean == name and 0 < len(clean) <= room:
        return name + suffix
    digest = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:_HASH_CHARS]
    clean = clean[:room - _HASH_CHARS - 1].rstrip(".") or "unnamed"
    return f"{clean}~{digest}{suffix}"


def path_in(folder: str | os.PathLike, name: str, suffix: str = "") -> Path:
    """folder/`safe_file_name(name, suffix)`, checked to lie directly in `folder`."""
    path = Path(folder) / safe_file_name(name, suffix)
    if os.path.dirname(os.path.normpath(path)) != os.path.normpath(folder):
        raise InputError(f"the file name built from {_short(name)!r} leaves its folder "
                         f"{os.fspath(folder)!r}")
    return path


# -- output folders: a manifest, a lock, built aside and swapped in ----------------------------

# Written last into every output folder: the command and every file it wrote (bytes, SHA-256).
# An existing folder is replaced only if it is empty or holds exactly what its manifest lists.
MANIFEST = "manifest.json"
_MANIFEST_KEYS = {"written_by", "command", "files"}
_WRITTEN_BY = "suspension-validation suite"


@dataclass
class _Claim:
    """An output folder this process holds: the lock file's descriptor and path, the folders
    created to hold the lock (removed again if left empty), the command writing it and the
    identities of its inputs."""

    fd: int
    lock: Path
    created: list[Path]
    command: str
    inputs: dict[tuple, str]


_CLAIMS: dict[Path, _Claim] = {}


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _read_manifest(folder: Path) -> tuple[str, dict[str, tuple[int, str]]] | None:
    """(command, {relative path: (bytes, sha256)}) of a folder's manifest, or None if it is
    not one the suite wrote."""
    try:
        st = os.lstat(folder / MANIFEST)
        if not stat.S_ISREG(st.st_mode):
            return None
        doc = read_json(folder / MANIFEST, what="manifest")
    except (InputError, OSError):
        return None
    if not isinstance(doc, dict) or set(doc) != _MANIFEST_KEYS \
            or doc["written_by"] != _WRITTEN_BY or not isinstance(doc["command"], str) \
            or not isinstance(doc["files"], dict):
        return None
    listed = {}
    for rel, entry in doc["files"].items():
        parts = rel.split("/")
        if not rel or rel == MANIFEST or any(p in ("", ".", "..") for p in parts) \
                or not isinstance(entry, dict) or set(entry) != {"bytes", "sha256"} \
                or isinstance(entry["bytes"], bool) or not isinstance(entry["bytes"], int) \
                or not isinstance(entry["sha256"], str) \
                or not re.fullmatch(r"[0-9a-f]{64}", entry["sha256"]):
            return None
        listed[rel] = (entry["bytes"], entry["sha256"])
    return doc["command"], listed


def _audit(root: Path, command: str | None, inputs: Mapping[tuple, str]
           ) -> tuple[str | None, list[str]]:
    """Whether the folder `root` may be replaced whole by `command` (None: by any command of
    the suite): (None, the output folders of other runs nested in it, to carry over) if it
    holds nothing but the files its manifest lists, unchanged (some may be gone), and such
    nested output folders; (what is wrong, []) otherwise. Without a manifest, only nested
    output folders may be there (a folder created to hold them)."""
    try:
        entries = sorted(os.listdir(root))
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})", []
    if not entries:
        return None, []
    by = command or "run of this suite"
    written_by, listed = None, {}
    if MANIFEST in entries:
        manifest = _read_manifest(root)
        if manifest is None:
            return f"holds a {MANIFEST} that this suite did not write", []
        written_by, listed = manifest
        if command is not None and written_by != command:
            return f"was written by {written_by}, not by {command}", []
    unlisted = "" if written_by else f" (it has no {MANIFEST})"
    folders = {"/".join(rel.split("/")[:i]) for rel in listed
               for i in range(1, rel.count("/") + 1)}
    nested: list[str] = []
    device = os.lstat(root).st_dev
    mounts = {Path(m).relative_to(root).as_posix() for m in _mount_points()
              if Path(m).is_relative_to(root) and Path(m) != root}

    def walk(folder: Path, prefix: str) -> str | None:
        for name in sorted(os.listdir(folder)):
            rel = prefix + name
            if rel == MANIFEST:
                continue
            path = folder / name
            st = os.lstat(path)
            if inputs.get(("file", st.st_dev, st.st_ino)):
                return f"holds {rel!r}, which is {inputs[('file', st.st_dev, st.st_ino)]}"
            if st.st_dev != device or rel in mounts:
                return f"holds {rel!r}, a mount point"
            if stat.S_ISDIR(st.st_mode) and rel in folders:
                problem = walk(path, rel + "/")
                if problem:
                    return problem
            elif stat.S_ISDIR(st.st_mode) and os.path.lexists(path / MANIFEST):
                problem, _ = _audit(path, None, inputs)
                if problem:
                    return f"holds {rel!r}, which {problem}"
                nested.append(rel)
            elif stat.S_ISREG(st.st_mode) and rel in listed:
                size, digest = listed[rel]
                if st.st_size != size or _sha256(path) != digest:
                    return f"holds {rel!r}, changed since {written_by} wrote it"
            else:
                return f"holds {rel!r}, which no earlier {by} wrote{unlisted}"
        return None

    try:
        problem = walk(root, "")
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})", []
    return problem, nested if problem is None else []


def _mount_points() -> set[str]:
    """Every mount point of this process (a bind mount of a folder of the same file system
    has that folder's device: only the mount table tells it); empty where there is none."""
    try:
        with open("/proc/self/mountinfo", encoding="utf-8", errors="surrogateescape") as fh:
            return {re.sub(r"\\([0-7]{3})", lambda m: chr(int(m.group(1), 8)), line.split()[4])
                    for line in fh if len(line.split()) > 4}
    except OSError:
        return set()


def _input_identities(inputs: Mapping[str, Sequence[str | os.PathLike]]) -> dict[tuple, str]:
    out: dict[tuple, str] = {}
    for option, paths in inputs.items():
        for p in paths:
            if p:
                key = _identity(p)
                if key[0] == "file":
                    out.setdefault(key, f"the input {option} {os.fspath(p)!r}")
    return out


def _lock(option: str, given: Path, target: Path) -> tuple[int, Path, list[Path]]:
    """Take the lock `.NAME.lock` beside the folder `target` (fcntl.flock, not waiting):
    InputError if another run holds it. Creates the folders above `target` if missing."""
    created = []
    missing = target.parent
    while not missing.exists():
        created.append(missing)
        missing = missing.parent
    lock = target.parent / f".{target.name}.lock"
    try:
        for folder in reversed(created):
            folder.mkdir()
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC
                         | os.O_NONBLOCK, 0o666 & ~_umask())
            held = os.fstat(fd)
            if not stat.S_ISREG(held.st_mode):
                os.close(fd)
                raise InputError(f"{option} {str(given)!r}: its lock {str(lock)!r} is not a "
                                 f"regular file")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise InputError(f"{option} {str(given)!r}: another run is writing this folder "
                                 f"(it holds {str(lock)!r}); wait for it to end or choose "
                                 f"another folder") from None
            try:  # the run that held it may have removed it: hold the file at the path
                now = os.stat(lock, follow_symlinks=False)
            except FileNotFoundError:
                os.close(fd)
                continue
            if (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino):
                if not _is_lock_file(fd, now):
                    os.close(fd)
                    raise InputError(f"{option} {str(given)!r}: {str(lock)!r}, where its lock "
                                     f"goes, is a file of something else (not empty, not one "
                                     f"process id, or linked elsewhere); move it away")
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return fd, lock, created
            os.close(fd)
    except OSError as exc:
        for folder in created:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise InputError(f"{option} {str(given)!r}: cannot create its lock {str(lock)!r} "
                         f"({exc.strerror or exc})") from None


def _is_lock_file(fd: int, st: os.stat_result) -> bool:
    """Only what a lock holds (nothing, or one run's process id) on its only link is taken as a
    lock; anything else at that path is a user's file, never truncated nor removed."""
    if st.st_nlink != 1 or st.st_size > _LOCK_MAX_BYTES:
        return False
    return re.fullmatch(rb"(\d+\n?)?", os.pread(fd, _LOCK_MAX_BYTES + 1, 0)) is not None


def _release(target: Path) -> None:
    claim = _CLAIMS.pop(target, None)
    if claim is None:
        return
    with contextlib.suppress(OSError):
        os.unlink(claim.lock)  # while still held: a run waiting on this file tries again
    os.close(claim.fd)
    for folder in claim.created:
        with contextlib.suppress(OSError):
            folder.rmdir()  # only if left empty (the run ended before its swap)


def release_output_folders() -> None:
    """Release every output folder this process claimed and did not swap in (a command that
    failed between `check_output_folder` and `staged_folder`); `suite.cli.run` calls it."""
    for target in list(_CLAIMS):
        _release(target)


def check_output_folder(option: str, path: str | os.PathLike, *, command: str,
                        inputs: Mapping[str, Sequence[str | os.PathLike]] = {}) -> Path:
    """Refuse an output folder that cannot be built aside and swapped in (`staged_folder`),
    then claim it for this run (a lock held until the swap; `release_output_folders`).

    Refused: a file or device where the folder should be; the working folder or a folder
    holding it; an input inside it (by path or by inode); an existing folder that is not empty
    and does not hold exactly what an earlier `command` wrote (its manifest, every other file
    listed there and unchanged; output folders of other runs nested in it are carried over);
    no writable folder to build it in; another run writing it."""
    given = Path(path)
    if os.fspath(path) == "":
        raise InputError(f"{option}: the path is empty")
    with _path_errors(option, given):
        target = _target(given)
        cwd = Path(os.path.realpath(os.getcwd()))
        if cwd.is_relative_to(target):
            raise InputError(f"{option} {str(given)!r} is the working folder or holds it, and "
                             f"an output folder is replaced whole: choose a new or empty folder")
        for opt, paths in inputs.items():
            for p in paths:
                if p and _target(p).is_relative_to(target):
                    raise InputError(f"{opt} {os.fspath(p)!r} lies inside {option} "
                                     f"{str(given)!r}, which is replaced whole")
        if target.exists() and not target.is_dir():
            raise InputError(f"{option}: {str(given)!r} exists and is not a folder")
        if os.path.ismount(target) or str(target) in _mount_points():
            raise InputError(f"{option}: {str(given)!r} is a mount point, which cannot be "
                             f"replaced: choose a folder inside it")
        ancestor = target.parent
        while not ancestor.exists():
            ancestor = ancestor.parent
        if not ancestor.is_dir():
            raise InputError(f"{option}: {str(ancestor)!r} is not a folder")
    _probe_writable(option, ancestor)
    if target in _CLAIMS:
        raise InputError(f"{option} {str(given)!r}: this run already writes this folder")
    fd, lock, created = _lock(option, given, target)
    claim = _Claim(fd, lock, created, command, _input_identities(inputs))
    _CLAIMS[target] = claim
    if target.exists():
        problem, _ = _audit(target, command, claim.inputs)
        if problem:
            _release(target)
            raise InputError(f"{option}: folder {str(given)!r} {problem}; it would be replaced "
                             f"whole: choose a new or empty folder")
    return given


def _write_manifest(staging: Path, command: str) -> None:
    listed = {}
    for folder, dirs, names in os.walk(staging):
        dirs.sort()
        for name in sorted(names):
            path = Path(folder) / name
            rel = path.relative_to(staging).as_posix()
            listed[rel] = {"bytes": path.stat().st_size, "sha256": _sha256(path)}
    write_json(staging / MANIFEST, {"written_by": _WRITTEN_BY, "command": command,
                                    "files": listed})


@contextlib.contextmanager
def staged_folder(path: str | os.PathLike, *, command: str) -> Iterator[Path]:
    """Build an output folder aside and swap it in when the block completes: an interrupted
    or failed run leaves the old folder as it was (or none), never a mix of new and old files.
    Yields the staging folder to write into; its manifest (`MANIFEST`) is written last.

    The folder is claimed as `check_output_folder` does if it was not (InputError if it may
    not be replaced), and checked again just before the swap: if it changed during the run
    into a folder that may not be replaced, nothing is swapped (WriteError). Output folders
    of other runs nested in the old folder are moved into the new one."""
    target = _target(path)
    if target not in _CLAIMS:
        check_output_folder("the output folder", path, command=command)
    claim = _CLAIMS[target]
    staging = None
    try:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(dir=target.parent,
                                            prefix=f".{target.name}.partial-"))
            os.chmod(staging, 0o777 & ~_umask())
        except OSError as exc:
            raise WriteError(f"could not create a folder beside {os.fspath(path)!r}: "
                             f"{exc.strerror or exc}") from None
        yield staging
        try:
            _write_manifest(staging, claim.command)
            with deferred_sigint():
                _swap(staging, target, path, claim)
        except OSError as exc:
            raise WriteError(f"could not write the folder {os.fspath(path)!r}: "
                             f"{exc.strerror or exc}") from None
    finally:
        if staging is not None and staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
        _release(target)


def _swap(staging: Path, target: Path, path: str | os.PathLike, claim: _Claim) -> None:
    """Rename `staging` to `target`, the old folder (re-checked) moved aside and removed, the
    output folders nested in it carried over."""
    if not os.path.lexists(target):
        os.rename(staging, target)
        return

    def refuse(problem: str) -> WriteError:
        return WriteError(f"could not replace the folder {os.fspath(path)!r}: it changed "
                          f"during the run and now {problem} (nothing was replaced)")

    problem, _ = _audit(target, claim.command, claim.inputs)
    if problem:
        raise refuse(problem)
    old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.old-"))
    previous = old / "previous"
    os.rename(target, previous)
    carried: list[str] = []
    try:
        problem, nested = _audit(previous, claim.command, claim.inputs)  # nobody writes it now
        if problem:
            raise refuse(problem)
        for rel in nested:
            if os.path.lexists(staging / rel):
                raise refuse(f"holds {rel!r}, a folder of another run where this one writes")
            (staging / rel).parent.mkdir(parents=True, exist_ok=True)
            os.rename(previous / rel, staging / rel)
            carried.append(rel)
        os.rename(staging, target)
    except BaseException:
        for rel in carried:
            with contextlib.suppress(OSError):
                os.rename(staging / rel, previous / rel)
        with contextlib.suppress(OSError):
            os.rename(previous, target)
        if not previous.exists():
            shutil.rmtree(old, ignore_errors=True)
        raise
    shutil.rmtree(old, ignore_errors=True)


# -- reading ---------------------------------------------------------------------------------


def _no_constants(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ValueError(f"duplicate key {key!r}")
        out[key] = value
    return out


def read_text(path: str | os.PathLike, *, what: str, max_bytes: int = _MAX_INPUT_BYTES) -> str:
    """The text of an input file, or InputError naming the file: missing, not a regular file,
    larger than `max_bytes`, or not UTF-8."""
    data = read_bytes(path, what=what, max_bytes=max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start})") from None


def read_bytes(path: str | os.PathLike, *, what: str, max_bytes: int = _MAX_INPUT_BYTES,
               error: type[InputError] = InputError) -> bytes:
    """The bytes of an input file, or `error` naming the file: missing, not a regular file (a
    FIFO or device would block or never end: refused before it is opened), or larger than
    `max_bytes`."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError as exc:
        raise error(f"{what} not found: {str(p)!r} ({exc.strerror})") from None
    except OSError as exc:
        raise error(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{what} {str(p)!r} is not a regular file")
    if st.st_size > max_bytes:
        raise error(f"{what} {str(p)!r} is {st.st_size} bytes, over the cap of "
                    f"{max_bytes} bytes")
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f"cannot read {what} {str(p)!r}: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # grew since the stat
        raise error(f"{what} {str(p)!r} is over the cap of {max_bytes} bytes")
    return data


def parse_json(text: str, *, source: str) -> Any:
    """Strict JSON: no NaN/Infinity literals, no duplicate keys; InputError naming `source`."""
    try:
        return json.loads(text, parse_constant=_no_constants, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise InputError(f"{source} is not JSON: {exc.msg} at line {exc.lineno}") from None
    except ValueError as exc:
        raise InputError(f"{source}: {exc}") from None


def read_json(path: str | os.PathLike, *, what: str, max_bytes: int = _MAX_INPUT_BYTES) -> Any:
    """A strict JSON input file, parsed (`read_text` then `parse_json`)."""
    return parse_json(read_text(path, what=what, max_bytes=max_bytes), source=f"{what} {str(path)!r}")


# -- fields of an input file -----------------------------------------------------------------


def _show(value: Any) -> str:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _FLOAT_MAX:
        return _big_int(value)
    try:
        text = repr(value)
    except ValueError:  # holds an integer of more digits than Python converts to text
        text = f"a {type(value).__name__}"
    return text if len(text) <= 60 else text[:57] + "..."


# The largest float; an integer literal beyond it (valid JSON and TOML) has no float value.
_FLOAT_MAX = sys.float_info.max


def _big_int(value: int) -> str:
    """An integer too large for a float, shown by its size (its digits may be thousands)."""
    digits = math.floor(value.bit_length() * math.log10(2)) + 1
    return f"an integer of about {digits} digits"


def number(value: Any, where: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite real number (not a string, not a boolean, not an integer literal beyond the
    largest float), or InputError naming `where`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{where} must be a number, got {_show(value)}")
    if isinstance(value, int) and abs(value) > _FLOAT_MAX:
        raise InputError(f"{where} must be a finite number, got {_big_int(value)} (beyond "
                         f"the largest float, {_FLOAT_MAX:.3g})")
    x = float(value)
    if not math.isfinite(x):
        raise InputError(f"{where} must be finite, got {x!r}")
    if positive and not x > 0:
        raise InputError(f"{where} must be > 0, got {x!r}")
    if nonnegative and not x >= 0:
        raise InputError(f"{where} must be >= 0, got {x!r}")
    return x


# Entries of a gains, controller or measurement matrix: the paper's gains are ~1e4 and a fast
# controller pole ~1e5; beyond 1e12 products overflow towards inf in the analysis (a C entry of
# 1e308 overflowed in K C and printed numpy's warnings before a message naming no file).
_MAX_MATRIX_ENTRY = 1e12


def matrix(value: Any, where: str, *, rows: int | None = None, cols: int | None = None
           ) -> np.ndarray:
    """A non-empty rectangular matrix of finite numbers of magnitude at most _MAX_MATRIX_ENTRY
    given as nested lists (rows x cols when given), or InputError naming `where`."""
    if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
        raise InputError(f"{where} must be a matrix (a list of rows), got "
                         f"{_show(value)}")
    width = len(value[0])
    if width == 0 or any(len(r) != width for r in value):
        raise InputError(f"{where} must be rectangular with non-empty rows, got row lengths "
                         f"{[len(r) for r in value]}")
    out = np.array([[number(x, f"{where}[{i}][{j}]") for j, x in enumerate(r)]
                    for i, r in enumerate(value)])
    if rows is not None and out.shape[0] != rows or cols is not None and out.shape[1] != cols:
        want = f"{rows if rows is not None else 'n'} x {cols if cols is not None else 'm'}"
        raise InputError(f"{where} must be {want}, got {out.shape[0]} x {out.shape[1]}")
    big = np.argwhere(np.abs(out) > _MAX_MATRIX_ENTRY)
    if big.size:
        i, j = big[0]
        raise InputError(f"{where}[{i}][{j}] is {float(out[i, j])!r}, beyond the cap of "
                         f"{_MAX_MATRIX_ENTRY:g} on a matrix entry")
    return out


def number_list(value: Any, where: str, *, length: int | None = None, positive: bool = False
                ) -> tuple[float, ...]:
    """A list of finite numbers (of `length` when given), or InputError naming `where`."""
    if not isinstance(value, list):
        raise InputError(f"{where} must be a list of numbers, got {_show(value)}")
    if length is not None and len(value) != length:
        raise InputError(f"{where} must list {length} numbers, got {len(value)}")
    return tuple(number(x, f"{where}[{i}]", positive=positive) for i, x in enumerate(value))


def string(value: Any, where: str) -> str:
    """A string of Unicode text, or InputError naming `where` (JSON's "\\ud800", a lone
    surrogate, is no character: no UTF-8 file, terminal or recording can hold it)."""
    if not isinstance(value, str):
        raise InputError(f"{where} must be a string, got {_show(value)}")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise InputError(f"{where} is not Unicode text: a lone surrogate at character "
                         f"{exc.start}") from None
    return value
