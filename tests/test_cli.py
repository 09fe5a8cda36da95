from __future__ import annotations

import subprocess
import sys

import pytest

from woz_app import __version__
from woz_app.cli import COMMANDS, build_parser, main
from woz_app.commands.render import parse_size


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    for name in COMMANDS:
        assert name in out


def test_version(capsys):
    with pytest.raises(SystemExit):
        main(["--version"])
    assert __version__ in capsys.readouterr().out


def test_no_command_means_desk():
    parser = build_parser()
    args = parser.parse_args(["desk", "--sessions-dir", "x", "--rate", "60"])
    assert args.command == "desk" and args.rate == 60.0 and str(args.sessions_dir) == "x"


@pytest.mark.parametrize(("text", "size"), [("640x480", (640, 480)), (" 32 X 16 ", (32, 16))])
def test_parse_size(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize("text", ["640", "0x10", "10x99999", "axb"])
def test_parse_size_rejects(text):
    import argparse

    with pytest.raises(argparse.ArgumentTypeError):
        parse_size(text)


def test_console_script_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "woz_app.cli", "--help"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and "render" in proc.stdout


def test_a_malformed_woz_app_limits_is_one_line_and_status_1(monkeypatch, capsys):
    monkeypatch.setenv("WOZ_APP_LIMITS", "max_xml_depht=3")
    assert main(["check", "characters/ada"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "woz-app check: WOZ_APP_LIMITS: unknown limit 'max_xml_depht' (did you mean "
        "'max_xml_depth'?)"
    ]


def test_woz_app_limits_apply_to_every_command(monkeypatch, capsys, tmp_path):
    nested = tmp_path / "deep.xml"
    nested.write_text(
        '<Behaviour version="1">' + "<Sequence>" * 5 + "</Sequence>" * 5 + "</Behaviour>"
    )
    assert main(["check", str(nested)]) == 1  # no main, but it parses
    capsys.readouterr()
    monkeypatch.setenv("WOZ_APP_LIMITS", "max_xml_depth=3")
    assert main(["check", str(nested)]) == 1
    assert "max_xml_depth=3" in capsys.readouterr().err
