"""The parameter store: versions, history, `use`, strict loads, atomic writes, the lock."""

import json
import os
import stat
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from params_helpers import assert_same_calibration, calibrations, make_calibration

from rclang.kinematics import CalibrationSource, CalibrationSourceError
from rclang.params import (
    CorruptStore,
    ForeignStore,
    InMemoryStore,
    ParameterStore,
    StoreError,
    StoreLocked,
    VersionNotFound,
    default_store_dir,
    diff,
)
from rclang.params.store import dumps_document

ROBOT = "sim-hayati1988"


@pytest.fixture(params=["directory", "memory"])
def open_store(request, tmp_path):
    """A function opening a store of either kind, seeded with raw documents by identity."""

    def opener(documents=None):
        if request.param == "memory":
            return InMemoryStore(documents)
        for identity, data in (documents or {}).items():
            (tmp_path / f"{identity}.json").write_bytes(data)
        return ParameterStore(tmp_path)

    return opener


@pytest.fixture
def store(open_store):
    return open_store()


def test_both_stores_are_calibration_sources(store):
    assert isinstance(store, CalibrationSource)


def test_an_empty_store_has_no_calibration(store):
    assert store.current(ROBOT) is None
    assert store.history(ROBOT) == ()
    assert store.identities() == ()
    assert store.raw(ROBOT) is None
    with pytest.raises(VersionNotFound, match="versions: none"):
        store.get(ROBOT, 1)


def test_save_numbers_versions_from_one_and_the_last_is_current(store):
    cals = [make_calibration(seed) for seed in range(3)]
    assert [store.save(c) for c in cals] == [1, 2, 3]
    current = store.current(ROBOT)
    assert current.version == 3
    assert_same_calibration(current, replace(cals[2], version=3))
    assert store.identities() == (ROBOT,)


def test_history_keeps_every_calibration_unchanged(store):
    cals = [make_calibration(seed) for seed in range(5)]
    for c in cals:
        store.save(c)
    history = store.history(ROBOT)
    assert [c.version for c in history] == [1, 2, 3, 4, 5]
    for k, (kept, saved) in enumerate(zip(history, cals, strict=True), start=1):
        assert_same_calibration(kept, replace(saved, version=k))
        assert_same_calibration(store.get(ROBOT, k), kept)


def test_save_stamps_the_time_only_when_the_calibration_has_none(store):
    store.save(make_calibration(created="2025-05-05T00:00:00+00:00"))
    store.save(make_calibration(created=""))
    first, second = store.history(ROBOT)
    assert first.created == "2025-05-05T00:00:00+00:00"
    assert second.created.endswith("+00:00") and second.created[:2] == "20"


def test_use_makes_an_earlier_calibration_current_as_a_new_entry(store):
    for seed in range(3):
        store.save(make_calibration(seed))
    before = store.history(ROBOT)
    assert store.use(ROBOT, 1) == 4
    history = store.history(ROBOT)
    assert len(history) == 4
    for old, kept in zip(before, history, strict=False):
        assert_same_calibration(old, kept)
    current = store.current(ROBOT)
    assert current.version == 4 and current.info["restored_from"] == 1
    assert np.array_equal(current.errors, before[0].errors)
    assert np.array_equal(current.covariance, before[0].covariance)


def test_use_of_a_missing_version_changes_nothing(store):
    store.save(make_calibration())
    raw = store.raw(ROBOT)
    with pytest.raises(VersionNotFound, match=r"no calibration version 7 \(versions: 1\)"):
        store.use(ROBOT, 7)
    with pytest.raises(VersionNotFound):
        store.use("sim-random-3", 1)
    assert store.raw(ROBOT) == raw
    assert store.identities() == (ROBOT,)


def test_robots_are_kept_apart(store):
    store.save(make_calibration(0, robot="sim-random-1"))
    store.save(make_calibration(1, robot="serial-A17"))
    assert store.identities() == ("serial-A17", "sim-random-1")
    assert store.current("sim-random-1").robot == "sim-random-1"
    assert store.current(ROBOT) is None


def test_a_document_copied_from_another_robot_is_foreign(open_store):
    source = InMemoryStore()
    source.save(make_calibration(robot="sim-random-1"))
    raw = source.raw("sim-random-1")
    store = open_store({ROBOT: raw})
    with pytest.raises(ForeignStore) as caught:
        store.current(ROBOT)
    message = str(caught.value)
    assert "'sim-random-1', not 'sim-hayati1988'" in message
    assert "rename it back to sim-random-1.json" in message
    assert store.where(ROBOT) in message
    with pytest.raises(ForeignStore):
        store.save(make_calibration())
    assert store.raw(ROBOT) == raw
    with pytest.raises(CalibrationSourceError):
        store.current(ROBOT)


def _document(**changes) -> dict:
    source = InMemoryStore()
    source.save(make_calibration())
    source.save(make_calibration(1))
    doc = json.loads(source.raw(ROBOT))
    doc.update(changes)
    return doc


def _bytes(doc) -> bytes:
    return json.dumps(doc).encode()


def _entry_of_another_robot() -> bytes:
    doc = _document()
    doc["history"][0]["robot"] = "sim-random-2"
    return _bytes(doc)


GOOD = InMemoryStore()
GOOD.save(make_calibration())
GOOD_BYTES = GOOD.raw(ROBOT)

BAD_DOCUMENTS = {
    "not JSON": (b"{this is not json", CorruptStore, "not valid JSON"),
    "truncated": (GOOD_BYTES[: len(GOOD_BYTES) // 2], CorruptStore, "truncated?"),
    "empty": (b"", CorruptStore, "empty"),
    "not UTF-8": (b"\xff\xfe{}", CorruptStore, "not UTF-8"),
    "NaN literal": (GOOD_BYTES.replace(b"0.1", b"NaN", 1), CorruptStore, "NaN is not JSON"),
    "duplicate key": (b'{"schema": 1, "schema": 2}', CorruptStore, "duplicate key 'schema'"),
    "another schema": (_bytes({"schema": "other", "robot": ROBOT}), CorruptStore, "'other'"),
    "a list": (b"[1, 2]", CorruptStore, "not an rclang parameter store"),
    "newer schema": (_bytes(_document(schema_version=2)), CorruptStore, "newer rclang"),
    "missing current": (
        _bytes({k: v for k, v in _document().items() if k != "current"}),
        CorruptStore,
        "missing current",
    ),
    "unknown key": (_bytes(_document(extra=1)), CorruptStore, "unknown key(s) extra"),
    "wrong units": (_bytes(_document(units={"length": "m"})), CorruptStore, "units"),
    "bad entry": (
        GOOD_BYTES.replace(b'"identifiable": true', b'"identifiable": 1', 1),
        CorruptStore,
        "current.parameters[0].identifiable: expected true or false",
    ),
    "versions out of order": (
        _bytes(_document(history=[_document()["current"]])),
        CorruptStore,
        "current.version 2 does not follow",
    ),
    "foreign": (_bytes(_document(robot="sim-nominal")), ForeignStore, "'sim-nominal'"),
    "foreign entry": (_entry_of_another_robot(), ForeignStore, "history[0]"),
}


@pytest.mark.parametrize("case", BAD_DOCUMENTS, ids=list(BAD_DOCUMENTS))
def test_a_bad_document_is_refused_naming_it_and_never_overwritten(open_store, case):
    data, error, problem = BAD_DOCUMENTS[case]
    store = open_store({ROBOT: data})
    for read in (store.current, store.history, lambda r: store.get(r, 1)):
        with pytest.raises(error) as caught:
            read(ROBOT)
        assert problem in str(caught.value)
        assert store.where(ROBOT) in str(caught.value)
    with pytest.raises(error):
        store.save(make_calibration(4))
    with pytest.raises(error):
        store.use(ROBOT, 1)
    with pytest.raises(error):
        store.check_writable(ROBOT)
    assert store.raw(ROBOT) == data


def test_a_bad_document_of_one_robot_does_not_stop_another(open_store):
    store = open_store({"sim-random-1": b"garbage"})
    assert store.save(make_calibration()) == 1
    assert store.current(ROBOT).version == 1


def test_an_identity_that_cannot_name_a_file_is_refused(store):
    for identity in ("../etc/passwd", "", ".hidden", "a b", "x" * 129):
        with pytest.raises(StoreError, match="cannot name a store file"):
            store.current(identity)
        with pytest.raises(StoreError, match="cannot name a store file"):
            store.save(make_calibration(robot=identity))
    assert store.identities() == ()


def test_a_calibration_the_store_could_not_read_back_is_refused_before_writing(store):
    store.save(make_calibration())
    raw = store.raw(ROBOT)
    with pytest.raises(TypeError, match=r"info\.plot"):
        store.save(make_calibration(info={"plot": object()}))
    assert store.raw(ROBOT) == raw


def test_a_second_writer_is_refused_while_the_first_writes(store, open_store):
    other = store if isinstance(store, InMemoryStore) else open_store()
    write = store._write
    refusals = []

    def write_while_another_tries(identity, data):
        with pytest.raises(StoreLocked) as caught:
            other.save(make_calibration(9))
        refusals.append(caught.value)
        write(identity, data)

    store._write = write_while_another_tries
    assert store.save(make_calibration()) == 1
    assert len(refusals) == 1
    holder = refusals[0].holder
    if isinstance(store, ParameterStore):
        assert holder.startswith(f"pid {os.getpid()} on ")
    else:
        assert holder.startswith("thread ")
    assert holder in str(refusals[0])
    del store._write
    assert store.save(make_calibration(1)) == 2
    assert len(store.history(ROBOT)) == 2


def test_a_writable_store_passes_the_check_and_keeps_its_documents(store):
    store.check_writable(ROBOT)
    assert store.identities() == () and store.raw(ROBOT) is None
    store.save(make_calibration())
    raw = store.raw(ROBOT)
    store.check_writable(ROBOT)
    assert store.raw(ROBOT) == raw and store.save(make_calibration(1)) == 2
    if isinstance(store, ParameterStore):  # the lock was released and no temporary is left
        assert sorted(os.listdir(store.directory)) == [f"{ROBOT}.json", f"{ROBOT}.lock"]
        assert (store.directory / f"{ROBOT}.lock").read_bytes() == b""


def test_the_writability_check_names_the_holder_of_the_lock(store, open_store):
    other = store if isinstance(store, InMemoryStore) else open_store()
    write = store._write
    refusals = []

    def write_while_another_checks(identity, data):
        with pytest.raises(StoreLocked) as caught:
            other.check_writable(ROBOT)
        refusals.append(caught.value)
        write(identity, data)

    store._write = write_while_another_checks
    store.save(make_calibration())
    (refused,) = refusals
    assert refused.holder in str(refused) and refused.holder.startswith(("pid ", "thread "))
    del store._write
    other.check_writable(ROBOT)  # free again once the writer is done


def test_the_writability_check_refuses_a_directory_it_cannot_write(tmp_path, monkeypatch):
    taken = tmp_path / "a-file"
    taken.write_text("not a directory")
    with pytest.raises(StoreError, match="cannot open the store"):
        ParameterStore(taken).check_writable(ROBOT)
    store = ParameterStore(tmp_path / "store")
    monkeypatch.setattr(store, "_temporary_name", lambda identity: tmp_path / "no" / "t.tmp")
    with pytest.raises(StoreError, match=rf"{ROBOT}\.json: cannot write: No such file"):
        store.check_writable(ROBOT)


def test_both_stores_write_the_same_document(tmp_path):
    memory, directory = InMemoryStore(), ParameterStore(tmp_path)
    for s in (memory, directory):
        s.save(make_calibration(0))
        s.save(make_calibration(1, robot="sim-random-4"))
        s.save(make_calibration(2))
    for identity in (ROBOT, "sim-random-4"):
        assert memory.raw(identity) == directory.raw(identity)
        assert memory.raw(identity) == (tmp_path / f"{identity}.json").read_bytes()


def test_a_store_opened_on_anothers_documents_reads_the_same(store):
    store.save(make_calibration())
    copy = InMemoryStore({ROBOT: store.raw(ROBOT)})
    assert_same_calibration(copy.current(ROBOT), store.current(ROBOT))


# ----- the directory store ----------------------------------------------------------------------


def test_default_store_dir_follows_flag_environment_then_xdg():
    assert str(default_store_dir({"RCLANG_STORE": "/s", "XDG_DATA_HOME": "/x"})) == "/s"
    assert str(default_store_dir({"XDG_DATA_HOME": "/x"})) == "/x/rclang/store"
    home = os.path.expanduser("~")
    assert str(default_store_dir({})) == f"{home}/.local/share/rclang/store"
    assert str(default_store_dir({"RCLANG_STORE": ""})) == f"{home}/.local/share/rclang/store"


def test_a_missing_directory_is_an_empty_store_until_the_first_save(tmp_path):
    store = ParameterStore(tmp_path / "a" / "b")
    assert store.identities() == ()
    assert store.current(ROBOT) is None
    assert not (tmp_path / "a").exists()
    store.save(make_calibration())
    assert (tmp_path / "a" / "b" / f"{ROBOT}.json").is_file()


def test_a_write_replaces_the_file_through_a_synced_temporary_beside_it(tmp_path, monkeypatch):
    store = ParameterStore(tmp_path)
    store.save(make_calibration())
    old_inode = os.stat(tmp_path / f"{ROBOT}.json").st_ino
    calls = []
    real_replace, real_fsync = os.replace, os.fsync

    def recording_replace(src, dst):
        calls.append(("replace", os.path.dirname(src), os.path.basename(src), dst))
        real_replace(src, dst)

    def recording_fsync(fd):
        calls.append(("fsync", stat.S_ISDIR(os.fstat(fd).st_mode)))
        real_fsync(fd)

    monkeypatch.setattr(os, "replace", recording_replace)
    monkeypatch.setattr(os, "fsync", recording_fsync)
    store.save(make_calibration(1))
    assert [c[0] for c in calls] == ["fsync", "replace", "fsync"]
    assert calls[0] == ("fsync", False)
    assert calls[1][1] == str(tmp_path) and calls[1][2].startswith(f".{ROBOT}.")
    assert calls[2] == ("fsync", True)
    assert os.stat(tmp_path / f"{ROBOT}.json").st_ino != old_inode
    assert sorted(os.listdir(tmp_path)) == [f"{ROBOT}.json", f"{ROBOT}.lock"]
    assert (tmp_path / f"{ROBOT}.lock").read_bytes() == b""


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    store = ParameterStore(tmp_path)
    store.save(make_calibration())
    raw = store.raw(ROBOT)

    def full_disk(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full_disk)
    with pytest.raises(StoreError, match="No space left on device; left unchanged"):
        store.save(make_calibration(1))
    monkeypatch.undo()
    assert store.raw(ROBOT) == raw
    assert sorted(os.listdir(tmp_path)) == [f"{ROBOT}.json", f"{ROBOT}.lock"]
    assert store.save(make_calibration(1)) == 2


def test_a_stale_temporary_is_removed_by_the_next_writer_and_others_are_left(tmp_path):
    store = ParameterStore(tmp_path)
    stale = tmp_path / f".{ROBOT}.0123456789abcdef.tmp"
    stale.write_bytes(b"half a docu")
    neighbour = tmp_path / f".{ROBOT}.x.0123456789abcdef.tmp"
    neighbour.write_bytes(b"another robot's")
    store.save(make_calibration())
    assert not stale.exists() and neighbour.exists()
    assert store.identities() == (ROBOT,)


def test_a_file_edited_behind_the_stores_back_is_read_again(tmp_path):
    store = ParameterStore(tmp_path)
    store.save(make_calibration())
    assert store.current(ROBOT).version == 1
    (tmp_path / f"{ROBOT}.json").write_bytes(b"{")
    with pytest.raises(CorruptStore):
        store.current(ROBOT)


# ----- diff -------------------------------------------------------------------------------------


def test_diff_of_a_calibration_with_itself_changes_nothing():
    cal = make_calibration()
    d = diff(cal, cal)
    assert not d.changed.any()
    assert not d.nominal_changed and not d.tool_changed
    assert np.all(d.delta[np.isfinite(d.delta)] == 0.0)


def test_diff_reports_b_minus_a_per_parameter():
    a, b = make_calibration(0), make_calibration(1)
    d = diff(a, b)
    assert d.names == tuple(a.nominal.parameter_names())
    assert np.array_equal(d.delta, b.errors - a.errors)
    assert np.array_equal(d.is_angle, a.nominal.parameter_is_angle())
    assert (d.version_a, d.version_b) == (a.version, b.version)


def test_diff_matches_parameters_by_name_across_models():
    a = make_calibration()
    nominal = a.nominal
    links = list(nominal.links)
    links[2] = replace(links[2], parallel=False)
    other = replace(nominal, links=tuple(links))
    P = other.n_parameters
    b = replace(
        a,
        nominal=other,
        errors=np.ones(P),
        std=np.ones(P),
        identifiable=np.ones(P, bool),
        covariance=np.eye(P),
    )
    d = diff(a, b)
    k = d.names.index("beta2")
    assert np.isnan(d.b[k]) and d.a[k] == a.errors[k]
    assert d.nominal_changed
    assert d.b[d.names.index("theta3")] == 1.0


@settings(max_examples=25, derandomize=True, deadline=None)
@given(calibrations())
def test_any_calibration_saved_is_what_current_returns(cal):
    store = InMemoryStore()
    assert store.save(cal) == 1
    stored = replace(cal, version=1, created=cal.created or store.current(cal.robot).created)
    assert_same_calibration(store.current(cal.robot), stored)
    assert_same_calibration(
        InMemoryStore({cal.robot: store.raw(cal.robot)}).get(cal.robot, 1), stored
    )


@pytest.mark.parametrize("below", ["", "sub/store"])
def test_a_store_path_that_is_or_runs_through_a_file_says_which_file(tmp_path, below):
    blocker = tmp_path / "plain"
    blocker.write_text("not a store\n")
    store = ParameterStore(blocker / below if below else blocker)
    with pytest.raises(StoreError, match=f"cannot be a directory: {blocker} is a file"):
        store.history("sim-hayati1988")


def test_a_memory_store_reading_overtaken_by_a_save_is_not_kept_as_the_current_one():
    """A reader whose look-up a writer in another thread overtakes sees the old document or the
    new one, and the next reading sees the new one (it used to keep the old one, cached under
    the new generation, until the next save)."""
    import threading

    store = InMemoryStore()
    store.save(make_calibration(0))
    assert store.current(ROBOT).version == 1

    class SavedWhileRead(dict):
        pending = make_calibration(1)

        def get(self, key, default=None):
            value = super().get(key, default)
            if self.pending is not None:
                cal, self.pending = self.pending, None
                writer = threading.Thread(target=store.save, args=(cal,))
                writer.start()
                writer.join(10.0)
                assert not writer.is_alive()
            return value

    store._documents = SavedWhileRead(store._documents)
    assert store.current(ROBOT).version in (1, 2)
    assert store.current(ROBOT).version == 2


_SCHEMA1 = Path(__file__).parent / "data" / "params-store-schema1.json"


def test_a_document_written_by_an_earlier_rclang_reads_and_is_written_back_to_the_byte(tmp_path):
    # written by the store before tables were encoded in whole-array calls: two calibrations
    # of five and four measurements
    (tmp_path / "sim-hayati1988.json").write_bytes(_SCHEMA1.read_bytes())
    store = ParameterStore(tmp_path)
    first, second = store.history("sim-hayati1988")
    assert (first.version, second.version) == (1, 2)
    assert_same_calibration(first, make_calibration(1, m=5, version=1, created=first.created))
    assert_same_calibration(second, make_calibration(2, m=4, version=2, created=second.created))
    assert second.measurements.q.tobytes() == make_calibration(2, m=4).measurements.q.tobytes()
    copy = InMemoryStore()
    copy.save(first)
    copy.save(second)
    assert copy.raw("sim-hayati1988") == _SCHEMA1.read_bytes()


_NUMBER = st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-(2**70), 2**70))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(st.lists(st.lists(_NUMBER, min_size=1, max_size=4), min_size=1, max_size=5))
def test_a_table_of_numbers_is_written_as_json_writes_each_row(rows):
    lines = dumps_document({"table": rows}).splitlines()
    assert lines[2:-2] == [f"    {json.dumps(row)}," for row in rows[:-1]] + [
        f"    {json.dumps(rows[-1])}"
    ]
    assert json.loads("\n".join(lines)) == {"table": rows}


@pytest.mark.parametrize("cut", [0.25, 0.5, 0.75, 0.99])
def test_a_document_cut_short_anywhere_is_called_truncated_and_says_what_to_do(open_store, cut):
    store = open_store({ROBOT: GOOD_BYTES[: int(len(GOOD_BYTES) * cut)]})
    with pytest.raises(CorruptStore) as e:
        store.current(ROBOT)
    assert "not valid JSON (truncated?)" in str(e.value)
    assert str(e.value).endswith(
        "restore it from a backup, or move it aside (keep it) and calibrate again, which starts "
        "a new file"
    )


def test_a_control_character_in_a_document_is_named_once(open_store):
    store = open_store({ROBOT: GOOD_BYTES.replace(b'"robot"', b'"ro\x00bot"', 1)})
    with pytest.raises(CorruptStore) as e:
        store.current(ROBOT)
    assert "Invalid control character at line" in str(e.value)
