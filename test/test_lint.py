"""Linters as tests, as ament_python packages do (ruff for style, mypy --strict on the code)."""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tool(name: str) -> str:
    path = shutil.which(name) or str(Path(sys.executable).with_name(name))
    assert Path(path).exists(), f'{name} not installed: run scripts/setup.sh --dev'
    return path


def test_ruff_finds_no_problems() -> None:
    proc = subprocess.run([_tool('ruff'), 'check', '--no-cache', '.'], cwd=ROOT,
                          capture_output=True, text=True, check=False, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_strict_finds_no_problems() -> None:
    proc = subprocess.run([_tool('mypy')], cwd=ROOT, capture_output=True, text=True,
                          check=False, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
