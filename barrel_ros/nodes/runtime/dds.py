"""The suite's DDS settings: its Fast DDS profile (``config/fastdds.xml``).

Fast DDS reads ``FASTRTPS_DEFAULT_PROFILES_FILE`` when the first participant is created, so
:func:`use_suite_profile` must run before ``rclpy.init``. A profile the user chose (the
variable already set, e.g. for a real rig's network) is left alone; the suite's settings are
then theirs to include. What the profile sets, and why, is in the file.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The variable Fast DDS 2.x reads its XML profiles from.
PROFILES_ENV = 'FASTRTPS_DEFAULT_PROFILES_FILE'


def suite_profile() -> Path:
    """The installed ``share/barrel_ros/config/fastdds.xml``."""
    from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

    return Path(get_package_share_directory('barrel_ros')) / 'config' / 'fastdds.xml'


def use_suite_profile() -> str:
    """Point Fast DDS at the suite's profile unless a profile is chosen already.

    Returns:
        The profile file Fast DDS will read ('' if none: the suite's is not installed).
    """
    chosen = os.environ.get(PROFILES_ENV, '')
    if chosen:
        return chosen
    path = suite_profile()
    if not path.is_file():
        return ''
    os.environ[PROFILES_ENV] = str(path)
    return str(path)
