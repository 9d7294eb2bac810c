"""One grammar for every command: -o/--output, --json, --debug/--quiet anywhere, help for all."""

import os
import re
import subprocess
import sys

import pytest

from ifrecon.cli import COMMANDS, build_parser, command_parsers, main
from tests.conftest import simple_demo

NAMES = [c.__name__.rsplit(".", 1)[1] for c in COMMANDS]
WRITERS = ["reconstruct", "check", "simulate", "view", "export", "demo", "train", "evaluate"]
PRINTERS = ["reconstruct", "metrics", "check", "simulate", "export", "demo", "train",
            "evaluate"]


def _help(command: str) -> str:
    return command_parsers()[command].format_help()


def _options(command: str) -> dict[str, str]:
    """Each option's flags and its help text, read from the command's --help."""
    text = _help(command).split("options:", 1)[1]
    out: dict[str, str] = {}
    current = None
    for line in text.splitlines():
        m = re.match(r"  (-[^ ].*?)(?:  +(\S.*))?$", line)
        if m:
            current = m.group(1)
            out[current] = m.group(2) or ""
        elif current and line.startswith(" " * 10):
            out[current] += " " + line.strip()
    return out


@pytest.mark.parametrize("command", NAMES)
def test_every_option_has_help(command):
    options = _options(command)
    assert options
    assert {k: v for k, v in options.items() if not v.strip()} == {}


@pytest.mark.parametrize("command", NAMES)
def test_debug_and_quiet_are_accepted_after_the_command(command):
    flags = _options(command)
    assert any(k.startswith("--debug") for k in flags)
    assert any("--quiet" in k for k in flags)


@pytest.mark.parametrize("command", WRITERS)
def test_every_writing_command_takes_dash_o(command):
    assert any(re.search(r"(^|, )-o\b", k) for k in _options(command)), _options(command)


@pytest.mark.parametrize("command", PRINTERS)
def test_json_is_a_flag_on_every_command_that_prints_results(command):
    assert "--json" in _options(command)


def test_out_stays_an_alias_of_output():
    args = build_parser().parse_args(["simulate", "--task", "pour", "--out", "x"])
    assert args.output == "x"
    args = build_parser().parse_args(["train", "d", "--out", "p"])
    assert args.output == "p"


def test_defaults_are_shown_in_help():
    assert "(default: xarm7)" in _options("simulate")["--robot xarm7|jaco2|NAME|FILE.toml"]


@pytest.mark.parametrize("command", NAMES)
def test_no_option_shows_an_empty_default(command):
    empty = {k: v for k, v in _options(command).items()
             if re.search(r"\(default: (None|False|)\)", v)}
    assert empty == {}


def test_quiet_after_the_command_silences_notes(tmp_path, capsys):
    folder = tmp_path / "in"
    from ifrecon import save

    save(simple_demo(300), folder / "a.csv")
    (folder / "b.csv").write_text("time\n1\n")
    assert main(["metrics", str(folder), "--quiet", "--json"]) == 2
    out, err = capsys.readouterr()
    assert out.startswith("{") and "b.csv" in err  # errors still print


def test_shell_completion_completes_commands_and_options(tmp_path):
    pytest.importorskip("argcomplete")
    out = tmp_path / "completions"
    for line, expected in (("ifrecon rec", "reconstruct"), ("ifrecon check --sol", "--solver")):
        env = os.environ | {"_ARGCOMPLETE": "1", "COMP_LINE": line,
                            "COMP_POINT": str(len(line)),
                            "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
        r = subprocess.run([sys.executable, "-c", "from ifrecon.cli import entry_point; "
                            "entry_point()"], env=env, capture_output=True, text=True,
                           timeout=60, check=False)
        assert r.returncode == 0, r.stderr
        assert expected in out.read_text().split("\v")[0]
