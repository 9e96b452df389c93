"""The command-line interface."""

from __future__ import annotations

import json
import subprocess
import sys

import cohydra
import pytest
from cohydra.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert cohydra.__version__ in capsys.readouterr().out


def test_no_command_prints_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "demo" in capsys.readouterr().err


def test_demo_writes_results(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--duration", "0.05", "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "cohydra run" in text and str(out) in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["duration"] == pytest.approx(0.05)
    assert (out / "position.png").is_file()


def test_demo_bad_gain_is_a_clean_error(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--duration", "0.05", "--gain", "-3", "--no-progress"]) == 1
    assert "gain" in capsys.readouterr().err


def test_python_dash_m() -> None:
    proc = subprocess.run([sys.executable, "-m", "cohydra", "--version"], capture_output=True, text=True, check=False)
    assert proc.returncode == 0
    assert proc.stdout.startswith("cohydra ")
