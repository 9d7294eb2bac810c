"""ifrecon.core.untrusted: what hostile text and names raise, and a safe is_file."""

import json
import tomllib
from pathlib import Path

import pytest

from ifrecon.core.untrusted import PARSE_ERRORS, PATH_ERRORS, READ_ERRORS, is_file


def test_is_file_of_a_regular_file(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("x")
    assert is_file(f) is True
    assert is_file(str(f)) is True


def test_is_file_of_a_folder_or_a_missing_name_is_false(tmp_path):
    assert is_file(tmp_path) is False
    assert is_file(tmp_path / "none.csv") is False


def test_is_file_of_a_300_character_name_is_false_without_raising(tmp_path):
    assert is_file(tmp_path / ("x" * 300)) is False


def test_is_file_of_a_name_with_a_nul_byte_is_false_without_raising(tmp_path):
    assert is_file(f"{tmp_path}/a\0b.csv") is False


def test_path_errors_are_what_path_operations_raise_on_hostile_names(tmp_path):
    for name in (f"{tmp_path}/a\0b", str(tmp_path / ("x" * 300))):
        with pytest.raises(PATH_ERRORS):
            Path(name).stat()


@pytest.mark.parametrize(("parse", "text"), [
    (json.loads, "1" * 5000),  # over the 4300-digit limit: a plain ValueError
    (json.loads, "[" * 100_000),  # RecursionError
    (json.loads, "{"),  # JSONDecodeError
    (tomllib.loads, "a = " + "1" * 5000),
    (tomllib.loads, "a = " + "[" * 100_000 + "]" * 100_000),
    (tomllib.loads, "a = = 1"),  # TOMLDecodeError
])
def test_parse_errors_cover_what_json_and_toml_raise_on_hostile_text(parse, text):
    with pytest.raises(PARSE_ERRORS):
        parse(text)


def test_read_errors_cover_bytes_that_are_not_utf8(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_bytes(b"a = '\xff'")
    with pytest.raises(READ_ERRORS):
        tomllib.loads(f.read_text(encoding="utf-8"))


def test_read_errors_include_every_parse_error():
    assert set(PARSE_ERRORS) <= set(READ_ERRORS)
    assert OSError in READ_ERRORS
