"""The parameter store: one JSON document per robot identity, written atomically under a lock.

`ParameterStore(directory)` keeps `<identity>.json` files in a directory; `InMemoryStore()` keeps
the same documents in memory for embedding (it never touches the file system). Both implement
`kinematics.CalibrationSource`: `current(identity)` returns the robot's current calibration and
never another robot's. `save` is the only mutation and is all-or-nothing; loads are strict.
The document layout and the guarantees are described in docs/calibration.md ("Parameter store").
"""

from __future__ import annotations

import abc
import contextlib
import datetime
import fcntl
import json
import math
import os
import re
import secrets
import shlex
import socket
import sys
import threading
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace
from itertools import chain
from pathlib import Path

import numpy as np

from ..kinematics import CalibratedModel, CalibrationSourceError
from .codec import (
    CodecError,
    decode_calibration,
    encode_calibration,
    encode_model,
    is_number_table,
)

__all__ = [
    "SCHEMA",
    "SCHEMA_VERSION",
    "CalibrationDiff",
    "CorruptStore",
    "ForeignStore",
    "InMemoryStore",
    "ParameterStore",
    "StoreError",
    "StoreLocked",
    "VersionNotFound",
    "check_identity",
    "data_home",
    "default_store_dir",
    "diff",
    "dumps_document",
    "fit_rms_mm",
    "fitted_residuals_mm",
]

SCHEMA = "rclang-params"
SCHEMA_VERSION = 1
UNITS = {"length": "mm", "angle": "rad"}
_DOC_KEYS = {"schema", "schema_version", "units", "robot", "current", "history"}
_IDENTITY = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,127}")


class StoreError(CalibrationSourceError):
    """A store operation that cannot be done; the message names the file and the problem.

    A `kinematics.CalibrationSourceError`, so the language can report it without importing params.
    """


class CorruptStore(StoreError):
    """A document that is not valid JSON, is truncated, has a foreign schema or bad contents."""


class ForeignStore(StoreError):
    """A document that holds another robot's calibration than its name (or the caller) says."""


class StoreLocked(StoreError):
    """Another writer holds the robot's lock; `holder` is what that writer recorded."""

    def __init__(self, message: str, holder: str):
        super().__init__(message)
        self.holder = holder


class VersionNotFound(StoreError):
    """No calibration with that version for that robot."""


def data_home(environ: Mapping[str, str] | None = None) -> Path:
    """The user's data directory: `$XDG_DATA_HOME`, else `~/.local/share`. A relative
    `$XDG_DATA_HOME` is ignored, as the XDG base directory spec says it must be."""
    env = os.environ if environ is None else environ
    if os.path.isabs(env.get("XDG_DATA_HOME", "")):
        return Path(env["XDG_DATA_HOME"])
    return Path("~/.local/share").expanduser()


def default_store_dir(environ: Mapping[str, str] | None = None) -> Path:
    """`$RCLANG_STORE`, else `rclang/store` in the user's data directory (`data_home`)."""
    env = os.environ if environ is None else environ
    if env.get("RCLANG_STORE"):
        return Path(env["RCLANG_STORE"]).expanduser()
    return data_home(env) / "rclang" / "store"


def check_identity(identity: str) -> str:
    """`identity` if it can name a store file (letters, digits, `.`, `_`, `-`; at most 128)."""
    if not isinstance(identity, str) or not _IDENTITY.fullmatch(identity):
        raise StoreError(
            f"robot identity {identity!r} cannot name a store file: use letters, digits, '.', "
            "'_' and '-', starting with a letter or digit, at most 128 characters"
        )
    return identity


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


# ----- the document -----------------------------------------------------------------------------


def dumps_document(doc) -> str:
    """JSON text, one item per line, but a list of numbers or a flat object on one line."""
    return _dump(doc, "") + "\n"


def _flat(v) -> bool:
    return not isinstance(v, dict | list)


def _is_finite_number_table(v: list) -> bool:
    if not is_number_table(v):
        return False
    try:
        return all(map(math.isfinite, chain.from_iterable(v)))
    except OverflowError:  # an int beyond a float's range: the general path writes it
        return False


def _dump(v, indent: str) -> str:
    inner = indent + "  "
    if isinstance(v, dict) and not all(_flat(x) for x in v.values()):
        items = [f"{inner}{json.dumps(k)}: {_dump(x, inner)}" for k, x in v.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(v, list) and not all(_flat(x) for x in v):
        if _is_finite_number_table(v):
            # a table of measurements: a row per line, each number as json.dumps writes a
            # finite float or an int (its repr), without a json.dumps call per row
            rows = (f"{inner}[{', '.join(map(repr, row))}]" for row in v)
            return "[\n" + ",\n".join(rows) + "\n" + indent + "]"
        return "[\n" + ",\n".join(inner + _dump(x, inner) for x in v) + "\n" + indent + "]"
    return json.dumps(v, allow_nan=False, ensure_ascii=False)


def _encode_document(robot: str, entries: tuple[CalibratedModel, ...]) -> bytes:
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "units": UNITS,
        "robot": robot,
        "current": encode_calibration(entries[-1]),
        "history": [encode_calibration(c) for c in entries[:-1]],
    }
    return dumps_document(doc).encode("utf-8")


def _reject_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _damaged(where: str, what: str) -> CorruptStore:
    """The refusal of a document whose bytes are damaged (cut short, overwritten), with what to
    do: the store never repairs a file by guessing."""
    return CorruptStore(
        f"{where}: {what}; it is left as it is: restore it from a backup, or move it aside (keep "
        "it) and calibrate again, which starts a new file"
    )


def _decode_document(data: bytes, where: str, identity: str) -> tuple[CalibratedModel, ...]:
    """All calibrations in the document, oldest first (the current one last); strict."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise _damaged(where, f"not UTF-8 text ({e.reason} at byte {e.start})") from None
    if not text.strip():
        raise _damaged(where, "the file is empty (truncated?)")
    try:
        doc = json.loads(text, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as e:
        # a document is one object: one that does not end with its brace was cut short
        end = text.rstrip()
        truncated = " (truncated?)" if e.pos >= len(end) or not end.endswith("}") else ""
        raise _damaged(
            where,
            f"not valid JSON{truncated}: {e.msg.removesuffix(' at')} at line {e.lineno} "
            f"column {e.colno}",
        ) from None
    except ValueError as e:
        raise CorruptStore(f"{where}: not valid JSON: {e}") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        found = doc.get("schema") if isinstance(doc, dict) else None
        raise CorruptStore(
            f"{where}: not an rclang parameter store document "
            f"(schema {found!r}, expected {SCHEMA!r})"
        )
    version = doc.get("schema_version")
    if version != SCHEMA_VERSION or isinstance(version, bool):
        newer = isinstance(version, int) and version > SCHEMA_VERSION
        raise CorruptStore(
            f"{where}: schema version {version!r} is not supported (this rclang reads "
            f"{SCHEMA_VERSION}){'; it was written by a newer rclang' if newer else ''}"
        )
    robot = doc.get("robot")
    if isinstance(robot, str) and robot != identity:
        raise ForeignStore(
            f"{where} holds the calibration of robot {robot!r}, not {identity!r}: the file was "
            f"renamed or copied from another robot's store; rename it back to {robot}.json, or "
            f"calibrate {identity!r} itself"
        )
    try:
        missing = _DOC_KEYS - doc.keys()
        unknown = doc.keys() - _DOC_KEYS
        if missing or unknown:
            problem = f"missing {', '.join(sorted(missing))}" if missing else ""
            problem += "; " if missing and unknown else ""
            problem += f"unknown key(s) {', '.join(sorted(unknown))}" if unknown else ""
            raise CodecError("document", problem)
        if doc["units"] != UNITS:
            raise CodecError("units", f"expected {UNITS}, got {doc['units']!r}")
        if not isinstance(robot, str):
            raise CodecError("robot", "expected a string")
        if not isinstance(doc["history"], list):
            raise CodecError("history", "expected a list")
        entries = [decode_calibration(c, f"history[{k}]") for k, c in enumerate(doc["history"])]
        entries.append(decode_calibration(doc["current"], "current"))
    except CodecError as e:
        raise CorruptStore(f"{where}: {e}") from None
    for k, cal in enumerate(entries):
        label = "current" if k == len(entries) - 1 else f"history[{k}]"
        if cal.robot != identity:
            raise ForeignStore(
                f"{where}: {label} is a calibration of robot {cal.robot!r}, not {identity!r}"
            )
        if cal.version < 1 or (k and cal.version <= entries[k - 1].version):
            raise CorruptStore(
                f"{where}: {label}.version {cal.version} does not follow the earlier versions "
                "(versions are integers from 1, increasing)"
            )
    return tuple(entries)


# ----- the shared logic -------------------------------------------------------------------------


class _Store(abc.ABC):
    """What both stores share: the document logic over `_read`, `_write`, `_lock`, `_names`."""

    def __init__(self) -> None:
        self._cache: dict[str, tuple[object, tuple[CalibratedModel, ...]]] = {}

    @abc.abstractmethod
    def _read(self, identity: str) -> tuple[bytes, object] | None:
        """The document's bytes and a key that changes whenever they do (None: no document)."""

    @abc.abstractmethod
    def _write(self, identity: str, data: bytes) -> None:
        """Replace the robot's document by `data`, atomically."""

    @abc.abstractmethod
    def _lock(self, identity: str) -> contextlib.AbstractContextManager:
        """Hold the robot's write lock, or raise `StoreLocked` naming the holder."""

    @abc.abstractmethod
    def _check_can_write(self, identity: str) -> None:
        """Raise `StoreError` if a new document for the robot could not be written now."""

    @abc.abstractmethod
    def _names(self) -> list[str]:
        """The identities with a document."""

    @abc.abstractmethod
    def where(self, identity: str) -> str:
        """Where the robot's document lives (a path, or `memory:<identity>`)."""

    def _load(self, identity: str) -> tuple[CalibratedModel, ...]:
        check_identity(identity)
        found = self._read(identity)
        if found is None:
            return ()
        data, key = found
        cached = self._cache.get(identity)
        if cached is not None and cached[0] == key:
            return cached[1]
        entries = _decode_document(data, self.where(identity), identity)
        self._cache[identity] = (key, entries)
        return entries

    # ----- reading --------------------------------------------------------------------------

    def current(self, identity: str) -> CalibratedModel | None:
        """The robot's current calibration, None if it has none; never another robot's."""
        entries = self._load(identity)
        return entries[-1] if entries else None

    def history(self, identity: str) -> tuple[CalibratedModel, ...]:
        """Every calibration of the robot, oldest first; the last one is current."""
        return self._load(identity)

    def get(self, identity: str, version: int) -> CalibratedModel:
        """One calibration by version; raises `VersionNotFound` listing those there are."""
        entries = self._load(identity)
        for cal in entries:
            if cal.version == version:
                return cal
        have = ", ".join(str(c.version) for c in entries) or "none"
        raise VersionNotFound(
            f"{self.where(identity)}: robot {identity!r} has no calibration version {version} "
            f"(versions: {have})"
        )

    def identities(self) -> tuple[str, ...]:
        """The robots with a document in this store, sorted."""
        return tuple(sorted(self._names()))

    def raw(self, identity: str) -> bytes | None:
        """The robot's document exactly as stored (None: no document), unchecked."""
        check_identity(identity)
        found = self._read(identity)
        return None if found is None else found[0]

    # ----- writing --------------------------------------------------------------------------

    def check_writable(self, identity: str) -> None:
        """Raise the `StoreError` a `save` for the robot would meet now, without saving: the lock
        is free (taken and released at once; `StoreLocked` names the holder), the robot's current
        document loads strictly, and a new one can be written beside it. For a caller about to do
        long work whose result it will save (a calibration probes for minutes): a lock taken
        after this check still refuses that save."""
        check_identity(identity)
        with self._lock(identity):
            self._load(identity)
            self._check_can_write(identity)

    def save(self, calibrated: CalibratedModel) -> int:
        """Append a calibration to its robot's history and make it current; returns its version.

        The version is assigned here (one more than the last); `created` is kept when set, else
        the time of saving. All or nothing: on any error the document is left as it was.
        """
        identity = check_identity(calibrated.robot)
        with self._lock(identity):
            entries = self._load(identity)
            version = entries[-1].version + 1 if entries else 1
            new = replace(calibrated, version=version, created=calibrated.created or _now())
            self._commit(identity, (*entries, new))
        return version

    def use(self, identity: str, version: int) -> int:
        """Make an earlier calibration current again, as a new history entry; returns its version.

        The new entry is a copy of `version` with `info["restored_from"] = version` and the time
        of this call as `created`.
        """
        check_identity(identity)
        with self._lock(identity):
            entries = self._load(identity)
            old = self.get(identity, version)
            new_version = entries[-1].version + 1
            new = replace(
                old,
                version=new_version,
                created=_now(),
                info={**old.info, "restored_from": version},
            )
            self._commit(identity, (*entries, new))
        return new_version

    def _commit(self, identity: str, entries: tuple[CalibratedModel, ...]) -> None:
        data = _encode_document(identity, entries)
        # never write what the strict load would refuse
        _decode_document(data, self.where(identity), identity)
        self._write(identity, data)
        self._cache.pop(identity, None)


# ----- the directory store ----------------------------------------------------------------------


class ParameterStore(_Store):
    """A directory of `<identity>.json` documents, each with its lock file `<identity>.lock`.

    Writes go to a temporary file in the same directory, which is flushed, fsynced and moved over
    the document with `os.replace`, and then the directory is fsynced: a reader sees the old or the
    new document, never a mixture, and a crash leaves the old one. A second writer is refused with
    `StoreLocked` naming the holder (an `fcntl.flock`, released by the OS if the holder dies).
    """

    def __init__(self, directory: str | os.PathLike | None = None):
        super().__init__()
        self.directory = Path(default_store_dir() if directory is None else directory)

    def __repr__(self) -> str:
        return f"ParameterStore({str(self.directory)!r})"

    def path(self, identity: str) -> Path:
        return self.directory / f"{check_identity(identity)}.json"

    def where(self, identity: str) -> str:
        return str(self.path(identity))

    def _read(self, identity: str) -> tuple[bytes, object] | None:
        path = self.path(identity)
        try:
            with open(path, "rb") as f:
                st = os.fstat(f.fileno())
                data = f.read()
        except FileNotFoundError:
            return None
        except NotADirectoryError:
            blocker = next(p for p in (self.directory, *self.directory.parents) if p.exists())
            raise StoreError(
                f"the store {self.directory} cannot be a directory: {blocker} is a file; give "
                "--store a directory (one that does not exist yet is made)"
            ) from None
        except OSError as e:
            raise StoreError(f"{path}: cannot read: {e.strerror}") from None
        return data, (st.st_ino, st.st_mtime_ns, st.st_size)

    def _names(self) -> list[str]:
        if not self.directory.is_dir():
            return []
        return [
            p.stem
            for p in self.directory.glob("*.json")
            if not p.name.startswith(".") and _IDENTITY.fullmatch(p.stem)
        ]

    @contextlib.contextmanager
    def _lock(self, identity: str) -> Iterator[None]:
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            lock_path = self.directory / f"{identity}.lock"
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as e:
            raise StoreError(f"{self.directory}: cannot open the store: {e.strerror}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 4096, 0).decode("utf-8", "replace").strip() or "unknown"
                raise StoreLocked(
                    f"{self.path(identity)} is being written by another process ({holder}); "
                    f"try again when it has finished (lock: {lock_path})",
                    holder,
                ) from None
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, _holder().encode("utf-8"), 0)
                self._remove_stale_temporaries(identity)
                yield
            finally:
                os.ftruncate(fd, 0)
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    def _check_can_write(self, identity: str) -> None:
        # exactly what a write does first: a temporary beside the document (a leftover of a
        # process killed here is removed by the next writer, as any temporary is)
        tmp = self._temporary_name(identity)
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            tmp.unlink()
        except OSError as e:
            raise StoreError(f"{self.path(identity)}: cannot write: {e.strerror}") from None

    def _temporary_name(self, identity: str) -> Path:
        return self.directory / f".{identity}.{secrets.token_hex(8)}.tmp"

    def _remove_stale_temporaries(self, identity: str) -> None:
        """Temporaries left by a writer that died; only the lock holder writes them."""
        pattern = re.compile(rf"\.{re.escape(identity)}\.[0-9a-f]{{16}}\.tmp")
        for p in self.directory.glob(f".{identity}.*.tmp"):
            if pattern.fullmatch(p.name):
                p.unlink(missing_ok=True)

    def _write(self, identity: str, data: bytes) -> None:
        path = self.path(identity)
        tmp = self._temporary_name(identity)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, path)
            except BaseException:
                tmp.unlink(missing_ok=True)
                raise
            dir_fd = os.open(self.directory, os.O_RDONLY)
            try:
                os.fsync(dir_fd)
            finally:
                os.close(dir_fd)
        except OSError as e:
            raise StoreError(f"{path}: cannot write: {e.strerror}; left unchanged") from None


def _holder() -> str:
    command = shlex.join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else "python"
    return f"pid {os.getpid()} on {socket.gethostname()}, {command[:200]}, since {_now()}"


# ----- the in-memory store ----------------------------------------------------------------------


class InMemoryStore(_Store):
    """The same store over a dict of documents, for embedding: it never touches the file system.

    `documents` seeds it with document bytes by identity (for example another store's `raw`).
    """

    def __init__(self, documents: Mapping[str, bytes] | None = None):
        super().__init__()
        # Each document with its generation, replaced as one item: a reader takes both in one
        # look-up, never new bytes with the old key (or old bytes with the new one, which the
        # cache would then keep as the document's current reading).
        self._documents: dict[str, tuple[bytes, int]] = {
            identity: (data, 0) for identity, data in (documents or {}).items()
        }
        self._held: dict[str, str] = {}
        self._guard = threading.Lock()

    def __repr__(self) -> str:
        return f"InMemoryStore({sorted(self._documents)})"

    def where(self, identity: str) -> str:
        return f"memory:{identity}"

    def _read(self, identity: str) -> tuple[bytes, object] | None:
        return self._documents.get(identity)

    def _write(self, identity: str, data: bytes) -> None:
        _, generation = self._documents.get(identity, (b"", 0))
        self._documents[identity] = (data, generation + 1)

    def _check_can_write(self, identity: str) -> None:
        """A dict can always take a document."""

    def _names(self) -> list[str]:
        return list(self._documents)

    @contextlib.contextmanager
    def _lock(self, identity: str) -> Iterator[None]:
        with self._guard:
            holder = self._held.get(identity)
            if holder is not None:
                raise StoreLocked(
                    f"{self.where(identity)} is being written by {holder}; try again when it has "
                    "finished",
                    holder,
                )
            self._held[identity] = f"thread {threading.current_thread().name}, since {_now()}"
        try:
            yield
        finally:
            with self._guard:
                del self._held[identity]


# ----- the fit's figures ------------------------------------------------------------------------


def fitted_residuals_mm(cal: CalibratedModel) -> np.ndarray | None:
    """(K, 3) world residuals of the measurements the fit used, mm; None when none were recorded.

    The store keeps a residual for every measurement, those a robust fit rejected
    (`info["rejected"]`) included, so that a figure of the fit computed from all of them would
    count the mis-seated touches it left out.
    """
    if cal.residuals_mm is None or not len(cal.residuals_mm):
        return None
    rejected = cal.info.get("rejected", [])
    indices = (
        [r.get("index") for r in rejected if isinstance(r, dict)]
        if isinstance(rejected, list)
        else []
    )
    keep = np.ones(len(cal.residuals_mm), dtype=bool)
    keep[[i for i in indices if type(i) is int and 0 <= i < len(keep)]] = False
    return cal.residuals_mm[keep] if keep.any() else None


def fit_rms_mm(cal: CalibratedModel, axis: int | None = None):
    """RMS of `fitted_residuals_mm`, mm: a float over all of them, or with `axis=0` an (3,) array
    for x, y and z; None when none were recorded."""
    r = fitted_residuals_mm(cal)
    if r is None:
        return None
    rms = np.sqrt(np.mean(r**2, axis=axis))
    return float(rms) if axis is None else rms


# ----- comparing calibrations -------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class CalibrationDiff:
    """Two calibrations side by side, parameter by parameter (mm and rad).

    Parameters are matched by name (a's order, then any only b has); a value is NaN where that
    calibration has no such parameter, and `std` is NaN where it was held.
    """

    robot_a: str
    version_a: int
    robot_b: str
    version_b: int
    names: tuple[str, ...]
    is_angle: np.ndarray
    a: np.ndarray
    b: np.ndarray
    std_a: np.ndarray
    std_b: np.ndarray
    identifiable_a: np.ndarray
    identifiable_b: np.ndarray
    sigma_a_mm: float
    sigma_b_mm: float
    nominal_changed: bool
    tool_changed: bool

    @property
    def delta(self) -> np.ndarray:
        """b - a, per parameter."""
        return self.b - self.a

    @property
    def changed(self) -> np.ndarray:
        """(P,) bool: parameters whose estimate differs."""
        return ~((self.a == self.b) | (np.isnan(self.a) & np.isnan(self.b)))


def diff(a: CalibratedModel, b: CalibratedModel) -> CalibrationDiff:
    """Compare two calibrations parameter by parameter (b relative to a)."""
    names_a, names_b = a.nominal.parameter_names(), b.nominal.parameter_names()
    names = tuple(names_a + [n for n in names_b if n not in set(names_a)])

    def aligned(cal: CalibratedModel, values: np.ndarray, fill):
        index = {n: k for k, n in enumerate(cal.nominal.parameter_names())}
        k = np.array([index.get(n, -1) for n in names])
        out = np.where(k >= 0, values[np.maximum(k, 0)], fill)
        out.setflags(write=False)
        return out

    angle_a = aligned(a, a.nominal.parameter_is_angle(), False)
    angle_b = aligned(b, b.nominal.parameter_is_angle(), False)
    return CalibrationDiff(
        robot_a=a.robot,
        version_a=a.version,
        robot_b=b.robot,
        version_b=b.version,
        names=names,
        is_angle=angle_a | angle_b,
        a=aligned(a, a.errors, np.nan),
        b=aligned(b, b.errors, np.nan),
        std_a=aligned(a, a.std, np.nan),
        std_b=aligned(b, b.std, np.nan),
        identifiable_a=aligned(a, a.identifiable, False),
        identifiable_b=aligned(b, b.identifiable, False),
        sigma_a_mm=float(a.sigma_mm),
        sigma_b_mm=float(b.sigma_mm),
        nominal_changed=encode_model(a.nominal) != encode_model(b.nominal),
        tool_changed=not np.array_equal(a.tool, b.tool),
    )
