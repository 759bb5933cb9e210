"""ament_python package definition for barrel_ros.

Installed two ways:
* ``colcon build`` on a ROS 2 Jazzy machine: ``setup.cfg`` puts the console scripts in
  ``lib/barrel_ros`` where ``ros2 run`` looks for them;
* ``scripts/setup.sh`` (PyPI only): ``pip install .`` into ``.venv``, then links
  ``.venv/lib/barrel_ros/<exe>`` to the console scripts pip wrote in ``.venv/bin``.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'barrel_ros'

# One table for every executable: `ros2 run barrel_ros <name>` and the console script agree.
EXECUTABLES = {
    'rig_report': 'barrel_ros.cli.rig_report:main',
    'simulate': 'barrel_ros.cli.simulate:main',
    'analyze': 'barrel_ros.cli.analyze:main',
    'identify': 'barrel_ros.cli.identify:main',
    'compare': 'barrel_ros.cli.compare:main',
    'montecarlo': 'barrel_ros.cli.montecarlo:main',
    'tune': 'barrel_ros.cli.tune:main',
    'replay_offline': 'barrel_ros.cli.replay_offline:main',
    'replay': 'barrel_ros.nodes.replay_node:main',
    'plant': 'barrel_ros.nodes.plant_node:main',
    'observer': 'barrel_ros.nodes.observer_node:main',
    'controller': 'barrel_ros.nodes.controller_node:main',
    'trajectory': 'barrel_ros.nodes.trajectory_node:main',
    'recorder': 'barrel_ros.nodes.recorder_node:main',
    'viewer': 'barrel_ros.nodes.viewer_node:main',
    'group': 'barrel_ros.nodes.group:main',
    'wait_for_rig': 'barrel_ros.nodes.wait_for_rig:main',
    'free_domain': 'barrel_ros.nodes.free_domain:main',
}

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(include=[PACKAGE, f'{PACKAGE}.*']),
    package_data={PACKAGE: ['py.typed', 'nodes/runtime/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
        (f'share/{PACKAGE}', ['package.xml']),
        (f'share/{PACKAGE}/config', sorted(glob('config/*.yaml') + glob('config/*.json'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='barrel_ros maintainers',
    maintainer_email='barrel-ros@example.com',
    description='Electro-hydraulic barrel servo rig emulator, observer and sliding-mode control.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [f'{name} = {target}' for name, target in EXECUTABLES.items()],
    },
)
