"""The numerical core must import neither rclpy nor any ROS message package."""

import subprocess
import sys
from pathlib import Path

import barrel_ros.core

CORE = Path(barrel_ros.core.__file__).parent


def test_importing_every_core_module_loads_no_ros_package() -> None:
    modules = sorted(
        'barrel_ros.core.' + '.'.join(p.relative_to(CORE).with_suffix('').parts)
        for p in CORE.rglob('*.py') if p.name not in {'__init__.py', '__main__.py'})
    assert 'barrel_ros.core.rig.plant' in modules
    code = (
        'import importlib, sys\n'
        f'for m in {modules!r}: importlib.import_module(m)\n'
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in {'rclpy', 'rosidl_runtime_py'}"
        " or m.split('.')[0].endswith('_msgs'))\n"
        'print(bad)\n'
        'sys.exit(1 if bad else 0)\n'
    )
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          check=False, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
