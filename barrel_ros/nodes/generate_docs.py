"""Regenerate, or check, what the repository documents from its sources.

``python -m barrel_ros.nodes.generate_docs [--root DIR] [--check]`` (run in the repository)
writes, each from the one place it is defined:

* ``config/suite.yaml``: every parameter of the suite's nodes with its default, read from the
  nodes themselves: each node (plant, trajectory, observer, controller with either law,
  recorder, viewer) is constructed in this process with discovery off, exactly as it starts, and its
  declared parameters and descriptors are read back. A key that two or more nodes declare
  alike goes to the shared ``/**`` section; the writable (live-tuning) keys, whose start-up
  values come from the preset and may not be given in a file, are listed in a comment; keys
  set per run (:data:`PER_RUN`) are described, not given;
* ``config/rig.yaml``: the built-in rig parameters (:func:`~barrel_ros.core.rig.__main__.
  rig_yaml_text`);
* ``config/foxglove_layout.json``: the Foxglove layout of a run, from the contract
  (:mod:`barrel_ros.viz.foxglove_layout`);
* the README's generated sections, each between ``<!-- BEGIN generated: NAME -->`` and
  ``<!-- END generated: NAME -->``: the topic contract (:func:`barrel_ros.core.contract.
  markdown_table`), the control and rig parameter tables (the spec'd dataclasses), the nodes'
  parameter tables and the live-tuning table (from the same node declarations as the YAML).

``--check`` writes nothing and exits 1 naming every file or section that differs from what
its source gives (the test suite runs it), 0 if all match; 2 on a usage error.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import sys
import tempfile
import textwrap
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import yaml

from barrel_ros.core import contract
from barrel_ros.core.config import params_markdown

#: Keys set for each run by barrel_launch (its run YAML), never in config/suite.yaml, with why.
PER_RUN = {
    'bag': ('the bag directory to create, required, set per run (scripts/barrel_launch writes '
            'it into its run YAML). It is not given here: a parameter file overrides a later '
            '`-p bag:=...` on the command line, so an empty value here would hide it.'),
}
#: The nodes of a launched run, in the file's order.
ROLES = ('plant', 'trajectory', 'observer', 'controller', 'recorder', 'viewer')
#: Parameters rclpy declares on every node itself.
_RCLPY_KEYS = ('use_sim_time', 'start_type_description_service')
_WIDTH = 96


@dataclasses.dataclass(frozen=True)
class Declared:
    """One parameter as a node declares it.

    Attributes:
        node: The node's name.
        name: The parameter (dots for sections).
        value: Its default (the value a node started without parameters has).
        description: The descriptor's description (with unit and range for numbers).
        constraints: The descriptor's additional constraints ('' = none).
        writable: Whether it may change during a run (live tuning).
        law: The controller law the node ran with (controller only; '' otherwise).
    """

    node: str
    name: str
    value: Any
    description: str
    constraints: str
    writable: bool
    law: str = ''


# ------------------------------------------------------------------ the nodes' declarations
def _node_classes() -> dict[str, type]:
    from barrel_ros.nodes.controller_node import ControllerNode  # noqa: PLC0415
    from barrel_ros.nodes.observer_node import ObserverNode  # noqa: PLC0415
    from barrel_ros.nodes.plant_node import PlantNode  # noqa: PLC0415
    from barrel_ros.nodes.recorder_node import RecorderNode  # noqa: PLC0415
    from barrel_ros.nodes.trajectory_node import TrajectoryNode  # noqa: PLC0415
    from barrel_ros.nodes.viewer_node import ViewerNode  # noqa: PLC0415

    return {'plant': PlantNode, 'trajectory': TrajectoryNode, 'observer': ObserverNode,
            'controller': ControllerNode, 'recorder': RecorderNode, 'viewer': ViewerNode}


def _declared_by(cls: type, args: Sequence[str], law: str, keep: Callable[[str], bool]
                 ) -> list[Declared]:
    """Construct node ``cls`` with ``--ros-args`` ``args``; its declarations that ``keep``.

    In declaration order (the order of the node's code, which groups them).
    """
    import rclpy  # noqa: PLC0415

    rclpy.init(args=['--ros-args', '--log-level', 'warn', *args])
    try:
        node = cls()
        try:
            names = [n for n in node._parameters if keep(n) and n not in _RCLPY_KEYS]
            descriptors = node.describe_parameters(names)
            return [Declared(node.get_name(), n, node.get_parameter(n).value, d.description,
                             d.additional_constraints, not d.read_only, law)
                    for n, d in zip(names, descriptors, strict=True)]
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown()


def _in_section(section: str) -> Callable[[str], bool]:
    return lambda name: name.startswith(f'{section}.')


def declarations() -> list[Declared]:
    """Every parameter the suite's nodes declare (the controller once per law).

    The nodes are constructed in this process, with ROS discovery off (so a run on the same
    domain never sees them) and the recorder's bag in a temporary directory.
    """
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    from barrel_ros.core.control.presets import CONTROLLERS  # noqa: PLC0415
    from barrel_ros.nodes.runtime.transport import configure_transport  # noqa: PLC0415

    configure_transport()
    classes = _node_classes()
    out: list[Declared] = []
    with tempfile.TemporaryDirectory() as tmp:
        for role in ROLES:
            if role == 'controller':
                # the default law declares everything; the others add their own section
                default, *others = CONTROLLERS
                out += _declared_by(classes[role], [], default, lambda _n: True)
                for law in others:
                    out += _declared_by(classes[role], ['-p', f'controller:={law}'], law,
                                        _in_section(law))
            elif role == 'viewer':
                # on a free port: constructing it serves (a viewer running here is no error)
                from barrel_ros.nodes.viewer_node import DEFAULT_PORT  # noqa: PLC0415

                out += [dataclasses.replace(d, value=DEFAULT_PORT) if d.name == 'port' else d
                        for d in _declared_by(classes[role], ['-p', 'port:=0'], '',
                                              lambda _n: True)]
            elif role == 'recorder':
                out += _declared_by(classes[role], ['-p', f'bag:={tmp}/bag'], '',
                                    lambda n: n != 'bag')
                out.append(Declared(role, 'bag', '', PER_RUN['bag'], '', False))
            else:
                out += _declared_by(classes[role], [], '', lambda _n: True)
    return out


# ------------------------------------------------------------------ config/suite.yaml
def _scalar(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    return text.removesuffix('\n...').removesuffix('...').strip()


def _comment(text: str, indent: int) -> list[str]:
    pad = ' ' * indent
    return textwrap.wrap(text, _WIDTH - indent - 2, initial_indent=f'{pad}# ',
                         subsequent_indent=f'{pad}# ', break_on_hyphens=False)


def _describe(d: Declared) -> str:
    extra = f' ({d.constraints})' if d.constraints else ''
    return d.description + extra


def _tree_lines(entries: Sequence[Declared], indent: int) -> list[str]:
    """YAML lines of ``entries`` (dotted names nest), each after its description."""
    lines: list[str] = []
    done: set[str] = set()
    for d in entries:
        head, _, rest = d.name.partition('.')
        if not rest:
            if d.name in PER_RUN:
                lines += _comment(f'{d.name}: {PER_RUN[d.name]}', indent)
                continue
            lines += _comment(_describe(d), indent)
            lines.append(f'{" " * indent}{d.name}: {_scalar(d.value)}')
        elif head not in done:
            done.add(head)
            inner = [dataclasses.replace(e, name=e.name.partition('.')[2]) for e in entries
                     if e.name.partition('.')[0] == head and e.name.partition('.')[2]]
            lines.append(f'{" " * indent}{head}:')
            lines += _tree_lines(inner, indent + 2)
    return lines


def shared_keys(decls: Sequence[Declared]) -> set[str]:
    """Keys two or more nodes declare read-only alike (one default, one meaning): ``/**``'s.

    Two nodes' ``batch_period`` (the recorder's and the viewer's) have one default but two
    meanings: each stays its node's.
    """
    by_name: dict[str, list[Declared]] = {}
    for d in decls:
        if not d.writable and d.name not in PER_RUN:
            by_name.setdefault(d.name, []).append(d)
    return {n for n, ds in by_name.items()
            if len({d.node for d in ds}) >= 2 and len({repr(d.value) for d in ds}) == 1
            and len({d.description for d in ds}) == 1}


def _unique(decls: Sequence[Declared]) -> list[Declared]:
    seen: set[tuple[str, str]] = set()
    out = []
    for d in decls:
        if (d.node, d.name) not in seen:
            seen.add((d.node, d.name))
            out.append(d)
    return out


SUITE_HEADER = """\
# ros__parameters of every node of the barrel_ros suite, SI units throughout.
# Load with: <exe> --ros-args --params-file config/suite.yaml [--params-file run.yaml]
# (scripts/barrel_launch loads this file, then a generated one with the run's /** keys).
# Generated by `python -m barrel_ros.nodes.generate_docs` from the nodes' own declarations;
# every key has a ParameterDescriptor with description, unit and range (ros2 param describe
# <node> <key>). Do not edit: change the declaration and regenerate (a test checks).
"""


def suite_yaml(decls: Sequence[Declared]) -> str:
    """The text of ``config/suite.yaml`` for the declarations ``decls``."""
    shared = shared_keys(decls)
    fixed = [d for d in _unique(decls) if not d.writable]
    first: dict[str, Declared] = {}
    for d in fixed:
        if d.name in shared:
            first.setdefault(d.name, d)
    lines = [SUITE_HEADER.rstrip('\n'), '',
             '# Keys two or more nodes share (the run-level ones, recorded in /barrel/run_config).',
             '/**:', '  ros__parameters:']
    lines += _tree_lines(list(first.values()), 4)
    lines += ['', *_live_comment(decls)]
    for role in ROLES:
        own = [d for d in fixed if d.node == role and d.name not in shared]
        if own:
            lines += ['', f'{role}:', '  ros__parameters:', *_tree_lines(own, 4)]
    return '\n'.join(lines) + '\n'


def _live_comment(decls: Sequence[Declared]) -> list[str]:
    lines = ['# Live tuning (README "Live tuning"): writable during a run with `ros2 param set`,',
             '# checked and applied from the next sample. Start-up values of the gains come from',
             '# the preset and may not be given here or with -p; the soft limits come from above.']
    for label, names in live_rows(decls):
        lines += textwrap.wrap(f'{label}: ' + ', '.join(names), _WIDTH - 2,
                               initial_indent='#   ', subsequent_indent='#     ')
    return lines


def live_rows(decls: Sequence[Declared]) -> list[tuple[str, list[str]]]:
    """(node and law, writable keys) of every node with writable parameters."""
    rows: dict[str, list[str]] = {}
    for d in decls:
        if d.writable:
            label = f'{d.node} ({d.law})' if d.law and not d.name.startswith('safety.') \
                else d.node
            names = rows.setdefault(label, [])
            if d.name not in names:
                names.append(d.name)
    return list(rows.items())


# ------------------------------------------------------------------ README sections
#: The control parameter tables of the README: (heading, spec'd class).
def _control_classes() -> list[tuple[str, type]]:
    from barrel_ros.core.control.observer import ObserverParams  # noqa: PLC0415
    from barrel_ros.core.control.pivf import PivfParams  # noqa: PLC0415
    from barrel_ros.core.control.presets import ObserverRule, PivfRule, SmcRule  # noqa: PLC0415
    from barrel_ros.core.control.smc import SmcParams  # noqa: PLC0415
    from barrel_ros.core.control.trajectory import TRAJECTORY_KINDS, TrajectoryLimits  # noqa: PLC0415

    return [*TRAJECTORY_KINDS.items(), ('limits', TrajectoryLimits),
            ('observer (direct presets)', ObserverParams), ('smc (direct presets)', SmcParams),
            ('pivf (direct presets)', PivfParams), ('smc rule (tuned preset)', SmcRule),
            ('pivf rule (tuned preset)', PivfRule),
            ('observer rule (tuned preset)', ObserverRule)]


def control_parameters() -> str:
    """The README's control parameter tables."""
    return '\n\n'.join(f'#### {title}\n\n{params_markdown(cls)}'
                       for title, cls in _control_classes())


def rig_parameters() -> str:
    """The README's rig parameter table."""
    from barrel_ros.core.rig.params import RigParameters  # noqa: PLC0415

    return params_markdown(RigParameters)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    if isinstance(value, list | tuple):
        return '[' + ', '.join(_cell(v) for v in value) + ']'
    return f'`{value!r}`' if isinstance(value, str) else str(value).lower() \
        if isinstance(value, bool) else str(value)


def _md(text: str) -> str:
    """``text`` for a Markdown table cell (a ``|`` would end the cell)."""
    return text.replace('|', '\\|')


def node_parameters(decls: Sequence[Declared]) -> str:
    """The README's per-node parameter tables (the shared keys once, first)."""
    shared = shared_keys(decls)
    unique = _unique(decls)
    header = ['| key | default | description |', '|---|---|---|']
    first: dict[str, Declared] = {}
    for d in unique:
        if d.name in shared:
            first.setdefault(d.name, d)
    parts = ['**Every node** (`/**`; the run-level keys and the supervision every node of the '
             'control path shares):', '', *header,
             *(f'| `{d.name}` | {_cell(d.value)} | {_md(_describe(d))} |'
               for d in first.values())]
    for role in ROLES:
        own = [d for d in unique if d.node == role and d.name not in shared]
        if not own:
            continue
        parts += ['', f'**{role}**:', '', *header]
        for d in own:
            default = 'per run' if d.name in PER_RUN else (
                'the preset\'s (writable)' if d.writable and d.name.split('.')[0] in (
                    'smc', 'pivf', 'observer') else _cell(d.value)
                + (' (writable)' if d.writable else ''))
            law = f' ({d.law} runs)' if d.law and d.name.split('.')[0] in ('smc', 'pivf') \
                else ''
            parts.append(f'| `{d.name}`{law} | {default} | {_md(_describe(d))} |')
    return '\n'.join(parts)


def live_tuning(decls: Sequence[Declared]) -> str:
    """The README's live-tuning table: node, writable keys, where the start-up value is from."""
    rows = ['| node | writable | start-up value |', '|---|---|---|']
    for label, names in live_rows(decls):
        source = ('`config/suite.yaml`' if all(n.startswith('safety.') for n in names)
                  else "the preset's")
        rows.append(f'| `{label.split(" ")[0]}`{label[len(label.split(" ")[0]):]} | '
                    + ', '.join(f'`{n}`' for n in names) + f' | {source} |')
    return '\n'.join(rows)


def readme_sections(decls: Sequence[Declared]) -> dict[str, str]:
    """The README's generated sections by name."""
    return {'contract': contract.markdown_table(), 'control-parameters': control_parameters(),
            'rig-parameters': rig_parameters(), 'node-parameters': node_parameters(decls),
            'live-tuning': live_tuning(decls)}


_SECTION = re.compile(r'(<!-- BEGIN generated: (?P<name>[\w-]+) [^\n]*-->\n)(?P<body>.*?)'
                      r'(\n<!-- END generated: (?P=name) -->)', re.S)


def replace_sections(text: str, sections: dict[str, str]) -> tuple[str, list[str]]:
    """``text`` with each generated section replaced; also the names of missing sections."""
    found: set[str] = set()

    def body(m: re.Match[str]) -> str:
        name = m.group('name')
        if name not in sections:
            return m.group(0)
        found.add(name)
        return m.group(1) + sections[name] + m.group(4)

    new = _SECTION.sub(body, text)
    return new, sorted(set(sections) - found)


# ------------------------------------------------------------------ main
def outputs(root: Path) -> Iterator[tuple[Path, Callable[[str], str], str]]:
    """(file, its new text from its old, what it is) of everything this module writes."""
    from barrel_ros.core.rig.__main__ import rig_yaml_text  # noqa: PLC0415
    from barrel_ros.viz.foxglove_layout import layout_json  # noqa: PLC0415

    decls = declarations()
    suite = suite_yaml(decls)
    rig = rig_yaml_text()
    sections = readme_sections(decls)
    yield root / 'config' / 'suite.yaml', lambda _old: suite, 'the nodes\' parameters'
    yield root / 'config' / 'rig.yaml', lambda _old: rig, 'the built-in rig parameters'
    foxglove = layout_json()
    yield (root / 'config' / 'foxglove_layout.json', lambda _old: foxglove,
           'the Foxglove layout, from the contract')

    def readme(old: str) -> str:
        new, missing = replace_sections(old, sections)
        if missing:
            msg = f'{root / "README.md"} has no generated section {missing}'
            raise ValueError(msg)
        return new
    yield root / 'README.md', readme, 'the generated sections'


def main(argv: list[str] | None = None) -> int:
    """Entry point: regenerate (or ``--check``) the generated files."""
    parser = argparse.ArgumentParser(prog='generate_docs', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--root', type=Path, default=Path(),
                        help='the repository (default: the current directory)')
    parser.add_argument('--check', action='store_true',
                        help='write nothing; exit 1 if a generated file is out of date')
    args = parser.parse_args(argv)
    stale = []
    try:
        for path, make, what in outputs(args.root):
            old = path.read_text(encoding='utf-8') if path.exists() or path.name == 'README.md' \
                else ''
            new = make(old)
            if new == old:
                continue
            if args.check:
                stale.append(f'{path} ({what})')
            else:
                path.write_text(new, encoding='utf-8')
                print(f'generate_docs: wrote {path} ({what})')
    except (OSError, ValueError) as err:
        print(f'generate_docs: {err}', file=sys.stderr)
        return 2
    if stale:
        print('generate_docs: out of date, run `python -m barrel_ros.nodes.generate_docs`: '
              + '; '.join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
