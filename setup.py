"""Build script of the ament_python package moto_sim_node (Jazzy ``ros2 pkg create`` layout)."""

import os

from setuptools import find_packages, setup

package_name = 'moto_sim_node'
here = os.path.dirname(os.path.abspath(__file__))

# Executables, as `ros2 run moto_sim_node <exe>` and `python -m moto_sim_node.<module>` see
# them (docs/interface.md). To add one, add a line here: name -> module with a main().
# An entry is installed only while its module file exists, so a tree in which some nodes are
# still being written builds and installs the rest. test/test_colcon_layout.py checks that
# every installed one resolves through ament_index and starts.
EXECUTABLES = {
    'sim_node': 'moto_sim_node.sim_node',
    'controller_node': 'moto_sim_node.controller_node',
    'bag_recorder': 'moto_sim_node.bag.recorder',
    'bag_player': 'moto_sim_node.bag.player',
    'bag_report': 'moto_sim_node.bag.report',
    'demo': 'moto_sim_node.demo',
    'lean_steer_node': 'moto_sim_node.lean_steer_node',
    'envelope': 'moto_control.envelope',
    'ros2_control_bridge': 'moto_sim_node.ros2_control_bridge',
    'driver_emulator': 'moto_sim_node.driver_emulator',
    'bike_operator': 'moto_sim_node.bike_operator',
    'identify': 'moto_sim_node.identify',
}


def _module_exists(module):
    return os.path.isfile(os.path.join(here, *module.split('.')) + '.py')


def _config_data_files():
    """Install every file under config/ into share/<pkg>/config/, keeping subdirectories."""
    data_files = []
    for dirpath, _dirnames, filenames in sorted(os.walk(os.path.join(here, 'config'))):
        files = sorted(os.path.relpath(os.path.join(dirpath, f), here) for f in filenames
                       if not f.startswith('.'))
        if files:
            rel_dir = os.path.relpath(dirpath, here)
            data_files.append((os.path.join('share', package_name, rel_dir), files))
    return data_files


PACKAGES = find_packages(exclude=['test', 'test.*', 'bench', 'bench.*'])

console_scripts = [f'{name} = {module}:main' for name, module in EXECUTABLES.items()
                   if _module_exists(module)]

setup(
    name=package_name,
    version='0.1.0',
    packages=PACKAGES,
    package_data={pkg: ['py.typed'] for pkg in PACKAGES},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        *_config_data_files(),
        # robot models of the shipped Lagrangian parameter sets (tools/make_urdf.py)
        # launch files (launch/*.launch.py: `ros2 launch moto_sim_node <file>`)
        ('share/' + package_name + '/launch',
         sorted(os.path.join('launch', f) for f in os.listdir(os.path.join(here, 'launch'))
                if f.endswith('.launch.py'))),
        ('share/' + package_name + '/urdf',
         sorted(os.path.join('urdf', f) for f in os.listdir(os.path.join(here, 'urdf'))
                if f.endswith('.urdf'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='moto engineers',
    maintainer_email='eng@moto.example',
    description='Riderless motorcycle simulator and controller for ROS 2 Jazzy.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': console_scripts,
    },
)
