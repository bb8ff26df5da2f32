"""The CLI dispatcher: help, unknown input, and user errors as one line with exit 2."""

import subprocess
import sys

import pytest

from footteleop import cli
from footteleop.errors import ConfigError, RecordingError
from footteleop.paths import resolve_recording, robot_file


def test_help_lists_commands(capsys):
    assert cli.main([]) == 2
    out = capsys.readouterr().out
    assert "usage: footteleop" in out


def test_unknown_command_is_an_argparse_error():
    with pytest.raises(SystemExit) as exc:
        cli.main(["no-such-command"])
    assert exc.value.code == 2


def test_missing_recording_is_one_line():
    with pytest.raises(RecordingError) as exc:
        resolve_recording("definitely_absent_recording.csv")
    msg = str(exc.value)
    assert "\n" not in msg and "definitely_absent_recording.csv" in msg


def test_missing_robot_file_is_config_error():
    with pytest.raises(ConfigError):
        robot_file("no_such_config.toml")


def test_module_entry_point_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "footteleop", "--version"], capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0 and "footteleop" in proc.stdout
