"""The Foxglove layout: every series plots a real field of a recorded bag, named and in units.

The layout is evaluated here the way Foxglove evaluates it: each series' FoxQL path is applied
to the messages of a committed reference bag, decoded with rosbags (not with the suite's own
codec), and must give a finite number for every sample; the field it reads must be the field
its id names (a ``JointState``'s ``name`` at that index), angles and rates are shown in degrees
and nothing else is, and the panels the issue asks for are there.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import Reader

from barrel_ros.bag.encode import TYPESTORE
from barrel_ros.core import contract
from barrel_ros.viz.foxglove_layout import DEGREES, layout_json, unit_of

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / 'config' / 'foxglove_layout.json'
BAG = ROOT / 'bags' / 'reference' / 'sine_smc'
#: ``<topic>.<field>[<index>]`` with an optional ``.@degrees`` (what the layout uses of FoxQL).
PATH = re.compile(r'^(?P<topic>/[a-z_/]+)\.(?P<field>[a-z_]+)(?:\[(?P<index>\d+)\])?'
                  r'(?P<degrees>\.@degrees)?$')
TOPICS = {t.name: t for t in contract.RECORDED}


def panels(node: dict[str, Any]) -> Iterator[dict[str, Any]]:
    """Every panel of a layout's content tree."""
    kind = node['type']
    if kind == 'panel':
        yield node
    elif kind == 'split':
        for item in node['items']:
            yield from panels(item['content'])
    elif kind == 'tabs':
        for tab in node['tabs']:
            yield from panels(tab['content'])
    else:
        pytest.fail(f'unknown layout node type {kind!r}')


def committed() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(LAYOUT.read_text(encoding='utf-8'))
    return data


def series() -> list[dict[str, Any]]:
    return [s for p in panels(committed()['content']) if p['panelType'] == 'Plot'
            for s in p['config']['paths']]


def recorded(topic: str) -> list[Any]:
    """Every message of ``topic`` in the reference bag, decoded with rosbags."""
    with Reader(BAG) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        return [TYPESTORE.deserialize_cdr(raw, c.msgtype)
                for c, _t, raw in reader.messages(connections=conns)]


def test_the_committed_layout_is_the_one_the_contract_gives() -> None:
    assert LAYOUT.read_text(encoding='utf-8') == layout_json(), \
        'stale: run python -m barrel_ros.nodes.generate_docs'
    assert committed()['version'] == 1


@pytest.mark.parametrize('plotted', series(), ids=lambda s: s['id'])
def test_every_series_plots_the_field_it_names_from_a_recorded_bag(
        plotted: dict[str, Any]) -> None:
    m = PATH.match(plotted['value'])
    assert m, f'{plotted["value"]}: not a path of the form the layout uses'
    topic_name, field = plotted['id'].rsplit(':', 1)
    assert m['topic'] == topic_name
    topic = TOPICS[topic_name]  # a recorded topic: the same in the bag and live
    msgs = recorded(topic.name)
    assert len(msgs) == 5000
    if m['index'] is not None:
        assert m['field'] == 'position'
        i = int(m['index'])
        assert {msg.name[i] for msg in msgs} == {field}, f'{plotted["value"]} is not {field}'
        values = [msg.position[i] for msg in msgs]
    else:
        assert m['field'] == field
        values = [getattr(msg, field) for msg in msgs]
    # the sliding variable of the SMC and the rest: a number at every sample of the run
    assert all(math.isfinite(v) for v in values), plotted['value']
    assert bool(m['degrees']) == (unit_of(topic, field) in DEGREES), \
        f'{plotted["value"]}: {unit_of(topic, field)} shown as is, or not an angle in degrees'
    assert plotted['timestampMethod'] == 'receiveTime'  # the log time: viewer's = bag's


def test_the_tracking_error_plotted_is_the_encoder_angle_minus_the_reference() -> None:
    enc = {int(m.header.frame_id): m.position[0] for m in recorded(contract.ENCODER.name)}
    ref = {int(m.header.frame_id): m.position[0] for m in recorded(contract.REFERENCE.name)}
    i = contract.CONTROLLER_STATE.field_names.index('tracking_error')
    state = {int(m.header.frame_id): m.position[i]
             for m in recorded(contract.CONTROLLER_STATE.name)}
    assert state.keys() == enc.keys() == ref.keys()
    assert all(e == enc[k] - ref[k] for k, e in state.items())
    assert max(abs(e) for e in state.values()) > 1e-4  # a real error, not zeros


def test_the_layout_has_the_panels_a_run_is_watched_with() -> None:
    found = list(panels(committed()['content']))
    plotted = {s['id'] for s in series()}
    state = contract.CONTROLLER_STATE.name
    for needed in (f'{contract.ENCODER.name}:barrel_elevation', f'{contract.REFERENCE.name}:xd',
                   f'{state}:tracking_error', f'{state}:u', f'{state}:saturated',
                   f'{state}:s', f'{contract.PRESSURE_A.name}:fluid_pressure',
                   f'{contract.PRESSURE_B.name}:fluid_pressure',
                   f'{contract.ESTIMATE.name}:xi2', f'{contract.GROUND_TRUTH.name}:omega',
                   f'{contract.ESTIMATE.name}:d_hat',
                   f'{contract.GROUND_TRUTH.name}:disturbance'):
        assert needed in plotted, needed
    (diagnostics,) = [p for p in found if p['panelType'] == 'DiagnosticsSummary']
    assert diagnostics['config']['topicToRender'] == contract.DIAGNOSTICS.name
    assert [p for p in found if p['panelType'] == 'Parameters']
