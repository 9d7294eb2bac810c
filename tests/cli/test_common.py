"""ifrecon.cli.common: the argparse types, the shared options, claim() and the quiet notes."""

import argparse
from pathlib import Path

import pytest

from ifrecon import save
from ifrecon.cli import common
from ifrecon.cli.common import (
    add_output_arg,
    add_reconstruction_args,
    batch_bar,
    claim,
    count,
    existing,
    input_files,
    input_folders,
    note,
    params_from,
    positive,
    progress_bar,
    require_distinct_names,
    seconds,
    set_quiet,
)
from ifrecon.exceptions import BadInput, OutputRefused
from tests.conftest import simple_demo


@pytest.fixture
def quiet_restored():
    yield set_quiet
    set_quiet(False)


@pytest.mark.parametrize(("text", "value"), [("0", 0), ("7", 7), (" 12 ", 12)])
def test_count_accepts_an_integer_from_zero(text, value):
    assert count(text) == value


@pytest.mark.parametrize(("text", "message"), [
    ("-1", "-1 is below 0"), ("1.5", "'1.5' is not an integer"), ("x", "'x' is not an integer"),
    ("", "'' is not an integer"),
])
def test_count_refuses_a_negative_or_non_integer(text, message):
    with pytest.raises(argparse.ArgumentTypeError, match=f"^{message}$"):
        count(text)


def test_positive_accepts_one_and_refuses_zero():
    assert positive("1") == 1
    with pytest.raises(argparse.ArgumentTypeError, match="^0 is below 1$"):
        positive("0")


@pytest.mark.parametrize(("text", "value"), [("0.5", 0.5), ("3", 3.0), ("1e-3", 0.001)])
def test_seconds_accepts_a_finite_positive_duration(text, value):
    assert seconds(text) == value


@pytest.mark.parametrize("text", ["0", "-1", "inf", "nan", "-0"])
def test_seconds_refuses_zero_negative_and_non_finite(text):
    with pytest.raises(argparse.ArgumentTypeError, match=rf"^{text} is not a duration > 0"):
        seconds(text)


def test_seconds_refuses_text_that_is_no_number():
    with pytest.raises(argparse.ArgumentTypeError, match="'soon' is not a number of seconds"):
        seconds("soon")


def test_a_refused_type_exits_2_naming_the_option(capsys):
    parser = argparse.ArgumentParser(prog="p")
    parser.add_argument("--seed", type=count)
    with pytest.raises(SystemExit) as stop:
        parser.parse_args(["--seed", "-3"])
    assert stop.value.code == 2
    assert "argument --seed: -3 is below 0" in capsys.readouterr().err


def _parser(**kw):
    parser = argparse.ArgumentParser(prog="p")
    add_output_arg(parser, "where", **kw)
    return parser


@pytest.mark.parametrize("flag", ["-o", "--output", "--out"])
def test_output_has_three_spellings(flag):
    assert _parser().parse_args([flag, "x"]).output == "x"


def test_output_is_required_unless_it_has_a_default(capsys):
    with pytest.raises(SystemExit):
        _parser().parse_args([])
    assert _parser(default="d").parse_args([]).output == "d"
    assert _parser(required=False).parse_args([]).output is None


def test_output_dest_can_be_renamed():
    assert _parser(dest="html").parse_args(["-o", "x"]).html == "x"


def test_params_from_sets_what_was_given_over_the_defaults():
    parser = argparse.ArgumentParser()
    add_reconstruction_args(parser)
    params = params_from(parser.parse_args(["--epsilon-s", "0.3", "--delta", "0.05"]))
    assert (params.epsilon, params.epsilon_s, params.delta) == (100, 0.3, 0.05)
    assert params_from(parser.parse_args([])) == common.ReconstructionParams()


def test_epsilon_and_epsilon_s_are_exclusive_options(capsys):
    parser = argparse.ArgumentParser()
    add_reconstruction_args(parser)
    with pytest.raises(SystemExit):
        parser.parse_args(["--epsilon", "5", "--epsilon-s", "0.3"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_input_files_expand_folders_and_keep_files(tmp_path):
    save(simple_demo(), tmp_path / "in" / "b.csv")
    save(simple_demo(), tmp_path / "in" / "a.npz")
    save(simple_demo(), tmp_path / "c.csv")
    files = input_files([str(tmp_path / "in"), str(tmp_path / "c.csv")])
    assert [f.name for f in files] == ["a.npz", "b.csv", "c.csv"]


def test_input_folders_are_only_the_folders(tmp_path):
    (tmp_path / "f.csv").write_text("x")
    assert input_folders([str(tmp_path), str(tmp_path / "f.csv"), "sip-puff"]) == [str(tmp_path)]


def test_existing_keeps_the_names_on_disk_as_strings(tmp_path):
    (tmp_path / "f.csv").write_text("x")
    given = [tmp_path / "f.csv", str(tmp_path), "sip-puff", None, "", "a\0b", "x" * 300]
    assert existing(given) == [str(tmp_path / "f.csv"), str(tmp_path)]


def test_distinct_names_pass():
    require_distinct_names([Path("a/x.csv"), Path("a/y.csv"), Path("b/z.csv")], "DIR")


def test_two_inputs_of_one_name_are_refused_naming_both():
    with pytest.raises(BadInput, match=r"^DIR: two inputs are named x.csv \(a/x.csv and "
                                       r"b/x.csv\); rename one"):
        require_distinct_names([Path("a/x.csv"), Path("b/y.csv"), Path("b/x.csv")], "DIR")


@pytest.fixture
def earlier_output(tmp_path):
    """A folder an earlier ifrecon run wrote (replaceable with --force), holding t.csv."""
    from ifrecon.io.atomic import atomic_directory

    out = tmp_path / "out"
    with atomic_directory(out, "test") as stage:
        save(simple_demo(), stage / "t.csv")
    return out


def test_claim_lets_force_replace_an_earlier_output(tmp_path, earlier_output):
    save(simple_demo(), tmp_path / "in" / "a.csv")
    args = argparse.Namespace(force=True)
    assert claim(earlier_output, args, [str(tmp_path / "in")], folder=True) == earlier_output


def test_claim_refuses_a_folder_output_that_a_file_of_an_input_folder_links_into(
        tmp_path, earlier_output):
    (tmp_path / "in").mkdir()
    (tmp_path / "in" / "a.csv").symlink_to(earlier_output / "t.csv")
    with pytest.raises(OutputRefused, match="holds the input"):
        claim(earlier_output, argparse.Namespace(force=True), [str(tmp_path / "in")],
              folder=True)


def test_claim_ignores_names_that_are_no_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = argparse.Namespace(force=False)
    assert str(claim("xarm7", args, ["xarm7", "sip-puff", None], folder=True)) == "xarm7"


def test_claim_ignores_a_hostile_name_without_raising(tmp_path):
    args = argparse.Namespace()
    out = tmp_path / "o.csv"
    assert claim(out, args, ["a\0b", "x" * 300]) == out


def test_claim_refuses_an_output_that_is_an_input_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sip-puff").write_text("a file named like the interface")
    with pytest.raises(OutputRefused, match="is the input sip-puff"):
        claim("sip-puff", argparse.Namespace(), ["sip-puff"])


def test_claim_refuses_an_output_inside_an_input_folder(tmp_path):
    save(simple_demo(), tmp_path / "in" / "a.csv")
    with pytest.raises(OutputRefused, match="lies inside the input folder"):
        claim(tmp_path / "in" / "out.csv", argparse.Namespace(), [str(tmp_path / "in")])


def test_claim_passes_force_as_overwrite(tmp_path):
    out = tmp_path / "o.csv"
    save(simple_demo(), out)
    with pytest.raises(OutputRefused, match="pass --force"):
        claim(out, argparse.Namespace(force=False), [])
    assert claim(out, argparse.Namespace(force=True), []) == out


def test_note_prints_to_stderr_unless_quiet(capsys, quiet_restored):
    note("hello")
    assert capsys.readouterr() == ("", "hello\n")
    quiet_restored(True)
    note("hello")
    assert capsys.readouterr() == ("", "")


def test_batch_bar_off_a_terminal_is_a_silent_no_op(capsys):
    with batch_bar(10, "x", "file") as tick:
        tick(True)
    assert capsys.readouterr() == ("", "")


def test_progress_bar_off_a_terminal_is_a_silent_no_op(capsys):
    with progress_bar(10, "x", "demo") as step:
        step(3)
    assert capsys.readouterr() == ("", "")
