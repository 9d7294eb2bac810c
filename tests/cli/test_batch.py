"""ifrecon.cli.batch.Batch: bad files are collected, the batch goes on, the status says it."""

from pathlib import Path

import pytest

from ifrecon.cli.batch import Batch, FileFailure
from ifrecon.exceptions import BadInput, BadParameter, OutputFailed

FILES = [Path("a.csv"), Path("b.csv"), Path("c.csv")]


def _load(path):
    if path.name == "b.csv":
        raise BadInput("b.csv: field 'x' row 1: found nan; expected finite values")
    if path.name == "c.csv":
        raise RuntimeError("kaboom")
    return path.stem


def test_collect_returns_what_succeeded_and_records_each_failure():
    batch = Batch(list(FILES), "load")
    assert batch.collect(_load) == ["a"]
    assert batch.failures == [
        FileFailure("b.csv", "b.csv: field 'x' row 1: found nan; expected finite values"),
        FileFailure("c.csv", "RuntimeError: kaboom", internal=True)]
    assert batch.failed == {"b.csv", "c.csv"}


def test_each_goes_on_after_a_bad_file():
    batch = Batch(list(FILES), "load")
    done = []
    for path in batch:
        with batch.each(path):
            if path.name == "a.csv":
                raise BadParameter("epsilon", 0, "at least 1")
            done.append(path.name)
    assert done == ["b.csv", "c.csv"]
    assert [f.input for f in batch.failures] == ["a.csv"]


def test_fail_fast_raises_the_first_failure():
    batch = Batch(list(FILES), "load", fail_fast=True)
    with pytest.raises(BadInput, match="b.csv"):
        batch.collect(_load)
    assert batch.failures == []


def test_fail_fast_raises_an_internal_error_too():
    batch = Batch([Path("c.csv"), Path("a.csv")], "load", fail_fast=True)
    with pytest.raises(RuntimeError, match="kaboom"):
        batch.collect(_load)


def test_a_single_file_raises_its_error_rather_than_collecting_it():
    with pytest.raises(BadInput):
        Batch([Path("b.csv")], "load").collect(_load)
    with pytest.raises(RuntimeError):
        Batch([Path("c.csv")], "load").collect(_load)


def test_debug_raises_internal_errors_but_collects_bad_files():
    batch = Batch(list(FILES), "load", debug=True)
    with pytest.raises(RuntimeError, match="kaboom"):
        batch.collect(_load)
    assert [f.input for f in batch.failures] == ["b.csv"]


@pytest.mark.parametrize("error", [OutputFailed("o.csv", "disk full"), BrokenPipeError()])
def test_a_failure_of_the_output_stops_the_batch(error):
    batch = Batch(list(FILES), "reconstruct")
    with pytest.raises(type(error)), batch.each(FILES[0]):
        raise error
    assert batch.failures == []


def test_status_is_ok_when_nothing_failed():
    batch = Batch(list(FILES[:1]), "load")
    batch.collect(_load)
    assert batch.status() == 0
    assert batch.status(3) == 3


def test_status_is_1_after_only_internal_errors():
    batch = Batch([Path("a.csv"), Path("c.csv")], "load")
    batch.collect(_load)
    assert batch.status() == 1 and batch.status(3) == 1


def test_status_is_2_when_any_file_was_bad():
    batch = Batch(list(FILES), "load")
    batch.collect(_load)
    assert batch.status() == 2 and batch.status(3) == 2


def test_report_prints_each_failure_once_named_and_a_summary(capsys):
    batch = Batch(list(FILES), "load")
    batch.collect(_load)
    batch.report()
    assert capsys.readouterr().err.splitlines() == [
        "ifrecon: error: b.csv: field 'x' row 1: found nan; expected finite values",
        "ifrecon: internal error: c.csv: RuntimeError: kaboom",
        "ifrecon: load: 1 of 3 files done; 1 bad, 1 internal error(s) (rerun with --debug)"]


def test_report_is_silent_when_all_went_well(capsys):
    batch = Batch(list(FILES[:1]), "load")
    batch.collect(_load)
    batch.report()
    assert capsys.readouterr() == ("", "")


def test_a_failure_as_json():
    assert FileFailure("a.csv", "m").to_dict() == {"input": "a.csv", "error": "m",
                                                   "kind": "bad-input"}
    assert FileFailure("a.csv", "m", True).to_dict()["kind"] == "internal"


def test_require_some_stops_when_every_file_failed(capsys):
    batch = Batch([Path("b.csv"), Path("c.csv")], "reconstruct")
    batch.collect(_load)
    with pytest.raises(BadInput, match=r"^reconstruct: none of the 2 files could be processed; "
                                       r"nothing was written$"):
        batch.require_some()
    assert "0 of 2 files done" in capsys.readouterr().err  # the failures are reported first


def test_require_some_lets_a_batch_with_one_success_go_on(capsys):
    batch = Batch(list(FILES), "reconstruct")
    batch.collect(_load)
    batch.require_some()
    assert capsys.readouterr().err == ""


def test_require_some_of_no_files_does_not_stop():
    Batch([], "reconstruct").require_some()
