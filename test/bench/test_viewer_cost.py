"""The viewer's cost benchmark: the README's table is the committed measurement."""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'bench'))

import viewer_cost

ROOT = Path(__file__).resolve().parents[2]


def test_the_readme_cost_table_is_the_committed_measurement() -> None:
    report = json.loads((ROOT / 'docs' / 'bench' / 'viewer_cost.json').read_text())
    readme = (ROOT / 'README.md').read_text()
    assert f'{viewer_cost.COST_MARKER}\n{viewer_cost.cost_table(report)}\n' in readme
    # every arm ran to its end, and the viewer arms measured the viewer
    assert all(run['exit_status'] == 0 for res in report['rounds'] for run in res.values())
    assert set(report['summary']['per_arm']) == set(viewer_cost.ARMS)
