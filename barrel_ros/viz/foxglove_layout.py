"""The Foxglove layout of a run: ``config/foxglove_layout.json``, built from the contract.

One layout serves a live run (the ``viewer`` node) and a recorded bag alike: every series reads
a recorded topic of the contract by its field name (:func:`field_path`: the index into a
``JointState``'s ``position`` comes from the contract, so a renamed or reordered field changes
the layout, and a test holds the committed file to it), and is plotted at the message's log
time, which the viewer and the recorder give alike (the header stamp; the reference, published
ahead, is stamped with the time of its sample). Angles and angular rates are shown in degrees
(FoxQL's ``.@degrees``), the rest in SI units.

Built with ``foxglove.layouts`` (foxglove-sdk's own layout schema, the format Foxglove imports
with *Layout* → *Import from file*); ``python -m barrel_ros.nodes.generate_docs`` writes it.

Panels: tracking (θ and θd), tracking error, valve command and saturation, sliding variable;
port pressures, observer against ground truth (velocity, disturbance); diagnostics, and the
Parameters panel (the run's writable gains, live only).
"""

from __future__ import annotations

import json
from typing import Any

import foxglove.layouts as fl

from barrel_ros.core import contract

#: Units shown in degrees (FoxQL ``.@degrees``), and what they become.
DEGREES: dict[str, str] = {'rad': 'deg', 'rad/s': 'deg/s'}
#: Series colours, in order within a plot (the first is the measured or commanded signal).
COLORS = ('#1f77b4', '#d62728', '#2ca02c', '#ff7f0e')


def field_path(topic: contract.Topic, field: str) -> str:
    """The FoxQL path of field ``field`` of ``topic``: ``/barrel/controller/state.position[4]``.

    A named vector (``JointState``) carries its values in ``position`` in the contract's order;
    any other message names its field (``/barrel/pressure_a.fluid_pressure``).

    Raises:
        KeyError: If ``topic`` has no field ``field``.
    """
    if topic.msgtype == 'sensor_msgs/msg/JointState':
        return f'{topic.name}.position[{topic.field_names.index(field)}]'
    if topic.msgtype == 'sensor_msgs/msg/FluidPressure' and field == 'fluid_pressure':
        return f'{topic.name}.fluid_pressure'
    msg = f'{topic.name} has no field {field!r}'
    raise KeyError(msg)


def unit_of(topic: contract.Topic, field: str) -> str:
    """The SI unit of field ``field`` of ``topic`` (a pressure message's: Pa)."""
    if topic.msgtype == 'sensor_msgs/msg/FluidPressure':
        return 'Pa'
    return dict(topic.fields)[field]


def series(topic: contract.Topic, field: str, label: str, color: str) -> fl.PlotSeries:
    """One plotted signal, at log time, in degrees if its unit is an angle or a rate.

    Its ``id`` is ``<topic>:<field>`` (what a test checks the path against).
    """
    path = field_path(topic, field)
    if unit_of(topic, field) in DEGREES:
        path += '.@degrees'
    return fl.PlotSeries(value=path, id=f'{topic.name}:{field}', label=label, color=color,
                         enabled=True, timestamp_method='receiveTime')


def plot(title: str, unit: str, *signals: tuple[contract.Topic, str, str]) -> fl.PlotPanel:
    """A time plot of ``signals`` (topic, field, label) in ``unit``, synced with the others."""
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[series(t, f, label, COLORS[i]) for i, (t, f, label) in enumerate(signals)],
        show_legend=True, legend_display='floating', show_plot_values_in_legend=True,
        show_x_axis_labels=True, show_y_axis_labels=True, is_synced=True,
        x_axis_val='timestamp', y_axis_label=unit))


def layout() -> fl.Layout:
    """The run's layout (see the module docstring)."""
    enc, ref, state = contract.ENCODER, contract.REFERENCE, contract.CONTROLLER_STATE
    est, truth = contract.ESTIMATE, contract.GROUND_TRUTH
    control = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(proportion=1.4, content=plot(
            'Tracking θ and θd [deg]', 'deg',
            (enc, 'barrel_elevation', 'θ encoder'), (ref, 'xd', 'θd reference'))),
        fl.SplitItem(content=plot(
            'Tracking error e = θ − θd [deg]', 'deg', (state, 'tracking_error', 'e'))),
        fl.SplitItem(content=plot(
            'Valve command [V] and saturation', 'V', (state, 'u', 'u'),
            (state, 'saturated', 'saturated (1)'))),
        fl.SplitItem(content=plot(
            'Sliding variable s [rad/s²] (SMC)', 'rad/s²', (state, 's', 's'))),
    ])
    plant = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=plot(
            'Port pressures [Pa, absolute]', 'Pa',
            (contract.PRESSURE_A, 'fluid_pressure', 'P1 port A (cap)'),
            (contract.PRESSURE_B, 'fluid_pressure', 'P2 port B (rod)'))),
        fl.SplitItem(content=plot(
            'Observer: velocity ξ̂2 against truth [deg/s]', 'deg/s',
            (est, 'xi2', 'ξ̂2 estimate'), (truth, 'omega', 'θ̇ true (emulator)'))),
        fl.SplitItem(content=plot(
            'Observer: disturbance d̂ against truth [rad/s²]', 'rad/s²',
            (est, 'd_hat', 'd̂ estimate'), (truth, 'disturbance', 'd true (emulator)'))),
        fl.SplitItem(proportion=1.2, content=fl.TabContainer(tabs=[
            fl.TabItem(title='Diagnostics', content=fl.DiagnosticsSummaryPanel(
                title='Diagnostics', config=fl.DiagnosticsSummaryConfig(
                    topic_to_render=contract.DIAGNOSTICS.name, sort_by_level=True,
                    min_level=0))),
            fl.TabItem(title='Gains (live)', content=fl.ParametersPanel(title='Gains')),
        ])),
    ])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=control),
        fl.SplitItem(proportion=2, content=plant),
    ]))


def layout_json() -> str:
    """The text of ``config/foxglove_layout.json`` (indented, with a final newline)."""
    data: Any = json.loads(layout().to_json())
    return json.dumps(data, indent=2, ensure_ascii=False) + '\n'
