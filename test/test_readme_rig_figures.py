"""The README's figures of the default rig are what ``rig_report`` computes from its source."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from barrel_ros.core.rig.balancing import accumulator_bands
from barrel_ros.core.rig.linear import line_modes, natural_frequency_range
from barrel_ros.core.rig.params import RigParameters

README = (Path(__file__).resolve().parents[1] / 'README.md').read_text()
TWO_PI = 2.0 * math.pi


def _paragraph() -> str:
    start = README.index('Measured on the defaults (`rig_report`')
    return ' '.join(README[start:README.index('\n\n', start)].split())


def test_the_readme_gives_the_hold_frequency_range_rig_report_computes() -> None:
    found = natural_frequency_range(RigParameters())
    text = _paragraph()
    match = re.search(r'from ([\d.]+) Hz \(at ([\d.]+)°\) to ([\d.]+) Hz \(at ([\d.]+)°\)', text)
    assert match, text
    assert [float(g) for g in match.groups()] == pytest.approx(
        [found.low / TWO_PI, math.degrees(found.low_angle),
         found.high / TWO_PI, math.degrees(found.high_angle)], abs=0.051)


def test_the_readme_gives_the_hose_line_modes_rig_report_computes() -> None:
    params = RigParameters()
    text = _paragraph()
    at_36 = re.search(r'are (\d+) Hz \(cap line\) and (\d+) Hz \(rod line\) at 36°', text)
    others = re.search(r'(\d+)/(\d+) Hz at 20° and (\d+)/(\d+) Hz at 50°', text)
    assert at_36, text
    assert others, text
    stated = {36.0: at_36.groups(), 20.0: others.groups()[:2], 50.0: others.groups()[2:]}
    for deg, (cap, rod) in stated.items():
        modes = line_modes(params, math.radians(deg))
        assert (int(cap), int(rod)) == (round(modes.cap_line / TWO_PI),
                                        round(modes.rod_line / TWO_PI)), deg


def test_the_readme_gives_the_accumulator_bands_rig_report_computes() -> None:
    bands = accumulator_bands(RigParameters())
    text = _paragraph()
    match = re.search(r'Below ([\d.]+)° all three accumulators hold oil and share the flow '
                      r'(\d+)/(\d+)/(\d+) %; the first empties at ([\d.]+)°, the second at '
                      r'([\d.]+)°', text)
    assert match, text
    below, *shares = match.groups()[:4]
    first, second = match.groups()[4:]
    assert float(below) == float(first) == round(math.degrees(bands[0].end), 1)
    assert [int(s) for s in shares] == [round(100 * s) for s in bands[0].shares]
    assert float(second) == round(math.degrees(bands[1].end), 1)
