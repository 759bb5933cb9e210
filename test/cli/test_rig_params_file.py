"""The executables that take a rig parameter file refuse an incomplete or mistyped one in one line.

``simulate --rig-params`` and ``rig_report --params`` exit 2 with the core's message (the file,
the key and the fix) before running anything; no traceback, no bag.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from barrel_ros.cli import rig_report, simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'rig.yaml'


def _simulate(path: Path, tmp: Path) -> int:
    return simulate.main(['--duration', '0.02', '--rig-params', str(path),
                          '--bag', str(tmp / 'bag')])


def _rig_report(path: Path, tmp: Path) -> int:
    return rig_report.main(['--params', str(path), '--out', str(tmp / 'report')])


RUNNERS = {'simulate': _simulate, 'rig_report': _rig_report}


def _edited(tmp: Path, old: str, new: str) -> Path:
    text = CONFIG.read_text()
    assert old in text
    path = tmp / 'rig.yaml'
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize('runner', RUNNERS.values(), ids=RUNNERS.keys())
@pytest.mark.parametrize(('old', 'new', 'says'), [
    ('    damping: {value: 0.7, unit: "1", source: estimate}\n', '',
     'missing 1 key: valve.damping. A rig file must give every parameter'),
    ('    rated_flow:', '    rated_flw:',
     'valve.rated_flw: unknown key (did you mean valve.rated_flow?)'),
    ('inertia: {value: 450.0,', 'inertia: {value: "450",',
     "load.inertia: expected a number in kg*m^2, got the string '450'"),
], ids=['missing', 'unknown', 'string'])
def test_a_bad_rig_file_exits_2_with_one_line_naming_the_file_and_key(
        runner: Callable[[Path, Path], int], old: str, new: str, says: str, tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    path = _edited(tmp_path, old, new)
    assert runner(path, tmp_path) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1, err
    assert f'{path}: {says}' in err
    assert not (tmp_path / 'bag').exists()
    assert not (tmp_path / 'report').exists()
