"""ifrecon/io/ownership.py: what an output may replace, and what ifrecon wrote."""

import json

import pytest

from ifrecon import save
from ifrecon.exceptions import OutputRefused
from ifrecon.io.atomic import atomic_directory
from ifrecon.io.ownership import claim_output, written_by_ifrecon
from tests.conftest import simple_demo


def test_claim_output_refuses_symlinks_to_inputs(tmp_path):
    src = tmp_path / "x.csv"
    save(simple_demo(), src)
    link = tmp_path / "link.csv"
    link.symlink_to(src)
    with pytest.raises(OutputRefused, match="is the input"):
        claim_output(link, inputs=[src], overwrite=True)


# ------------------------------------------------------------- written_by_ifrecon
@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_saved_demonstration_is_written_by_ifrecon(tmp_path, suffix):
    f = tmp_path / f"d{suffix}"
    save(simple_demo(), f)
    assert written_by_ifrecon(f)


def test_a_csv_without_a_generator_line_is_not_ifrecon_s(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("# interface: sip-puff\ntime,x\n0,1\n")
    assert not written_by_ifrecon(f)


def test_a_generator_line_below_the_header_does_not_count(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("time,x\n# generator: ifrecon 1.0\n0,1\n")
    assert not written_by_ifrecon(f)


def test_a_generator_only_starting_with_ifrecon_is_not_ifrecon(tmp_path):
    f = tmp_path / "d.json"
    f.write_text(json.dumps({"generator": "ifreconstruct 2.0"}))
    assert not written_by_ifrecon(f)


@pytest.mark.parametrize(("name", "text", "ours"), [
    ("r.json", '{"generator": "ifrecon 0.1"}', True),
    ("r.json", '["ifrecon 0.1"]', False),
    ("r.json", "{not json", False),
    ("v.html", '<html><meta name="generator" content="ifrecon 0.1">', True),
    ("v.htm", "<html><title>ifrecon</title>", False),
    ("notes.txt", "# generator: ifrecon 0.1\n", False),  # no format ifrecon writes
])
def test_a_file_is_ifrecon_s_when_its_own_header_names_ifrecon(tmp_path, name, text, ours):
    f = tmp_path / name
    f.write_text(text)
    assert written_by_ifrecon(f) is ours


def test_an_ifrecon_file_is_not_ifrecon_s_output_of_another_kind(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    assert written_by_ifrecon(f, ".csv") and not written_by_ifrecon(f, ".json")


def test_a_symlink_to_an_ifrecon_file_is_not_ifrecon_s(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    (tmp_path / "link.csv").symlink_to(f)
    assert not written_by_ifrecon(tmp_path / "link.csv")


def test_a_marked_folder_is_ifrecon_s_until_a_file_is_added(tmp_path):
    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        (stage / "a.txt").write_text("a")
    assert written_by_ifrecon(out)
    (out / "mine.txt").write_text("mine")
    assert not written_by_ifrecon(out)


# ------------------------------------------------------------- claim_output
def test_claim_output_of_a_new_path_returns_it(tmp_path):
    assert claim_output(str(tmp_path / "new.csv")) == tmp_path / "new.csv"


def test_claim_output_names_the_callers_flag_for_an_earlier_output(tmp_path):
    f = tmp_path / "d.csv"
    save(simple_demo(), f)
    with pytest.raises(OutputRefused, match="pass --again to replace it"):
        claim_output(f, flag="--again")
    assert claim_output(f, overwrite=True) == f


def test_claim_output_refuses_an_output_inside_a_folder_being_read(tmp_path):
    with pytest.raises(OutputRefused, match="lies inside the input folder"):
        claim_output(tmp_path / "in" / "sub" / "o.csv", read_folders=[tmp_path / "in"])


def test_claim_output_refuses_a_folder_output_that_holds_an_input(tmp_path):
    with pytest.raises(OutputRefused, match="holds the input"):
        claim_output(tmp_path, inputs=[tmp_path / "in" / "d.csv"], folder=True)


def test_claim_output_takes_an_empty_folder_for_a_folder_output(tmp_path):
    (tmp_path / "out").mkdir()
    assert claim_output(tmp_path / "out", folder=True) == tmp_path / "out"


def test_claim_output_refuses_a_file_where_a_folder_is_wanted(tmp_path):
    f = tmp_path / "out"
    f.write_text("")
    with pytest.raises(OutputRefused, match="is an existing file; expected a folder"):
        claim_output(f, folder=True, overwrite=True)


def test_claim_output_replaces_a_file_only_as_the_kind_it_is_written_in(tmp_path):
    f = tmp_path / "d.hdf5"
    save(simple_demo(), tmp_path / "d.csv")
    (tmp_path / "d.csv").rename(f)  # ifrecon's CSV, under the name of an HDF5 output
    with pytest.raises(OutputRefused, match="not an ifrecon hdf5 file"):
        claim_output(f, overwrite=True, kind=".hdf5")
    assert claim_output(f, overwrite=True, kind=".csv") == f
