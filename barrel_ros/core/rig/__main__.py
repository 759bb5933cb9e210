"""Print the rig's default parameters: ``python -m barrel_ros.core.rig --yaml | --markdown``."""

from __future__ import annotations

import argparse
from collections.abc import Mapping

from barrel_ros.core.config import params_markdown, section_yaml_lines
from barrel_ros.core.rig.params import RigParameters

YAML_HEADER = """\
# Rig emulator parameters: every physical parameter of the barrel servo rig.
#
# Each entry: {value, unit, source}. Values may be given in any unit listed in
# barrel_ros/core/config.py UNIT_CONVERSIONS (e.g. {value: 30, unit: "L/min"}); they are
# converted to SI and validated (type, finite, range, consistency) on load.
# source: paper = Zou 2020 section IV; estimate / designed = plant_model.md section 3 reasoning.
# A rig file must give every key (a missing one is an error, not a silent default); a file that
# overrides only some keys says so with a top-level `base: defaults` line next to `rig:`.
# Regenerate from the defaults with: python -m barrel_ros.core.rig --yaml > config/rig.yaml
"""


def rig_yaml_text(params: RigParameters | None = None, *,
                  sources: Mapping[str, str] | None = None,
                  notes: Mapping[str, str] | None = None, header: str = YAML_HEADER) -> str:
    """The YAML text of ``params`` (default: the defaults), as in ``config/rig.yaml``.

    Args:
        params: The parameters.
        sources: Source to record instead of the declared one, by dotted key.
        notes: An extra comment line before an entry, by dotted key.
        header: Comment block at the top of the file.
    """
    lines = section_yaml_lines(params or RigParameters(), 2, sources=sources, notes=notes)
    return header + 'rig:\n' + '\n'.join(lines) + '\n'


def main() -> None:
    """Print the default parameter set as YAML or as a Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__)
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--yaml', action='store_true', help='the config/rig.yaml text')
    group.add_argument('--markdown', action='store_true', help='a Markdown parameter table')
    args = parser.parse_args()
    if args.yaml:
        print(rig_yaml_text(), end='')
    else:
        print(params_markdown(RigParameters))


if __name__ == '__main__':
    main()
