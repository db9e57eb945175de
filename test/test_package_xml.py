"""
package.xml declares every third-party module the packages import.

Each import of ``moto_dynamics``, ``moto_control`` and ``moto_sim_node`` maps to its rosdep key
(ros/rosdistro ``rosdep/python.yaml``); the ones without a key are named in package.xml's
comment and in the README's colcon section.
"""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

REPO = Path(__file__).resolve().parent.parent
#: top-level module -> rosdep key (None: no key; from pip, named in package.xml and README)
KEYS = {
    'rclpy': 'rclpy', 'builtin_interfaces': 'builtin_interfaces',
    'diagnostic_msgs': 'diagnostic_msgs', 'geometry_msgs': 'geometry_msgs',
    'nav_msgs': 'nav_msgs', 'rcl_interfaces': 'rcl_interfaces', 'rosgraph_msgs': 'rosgraph_msgs',
    'sensor_msgs': 'sensor_msgs', 'std_msgs': 'std_msgs', 'std_srvs': 'std_srvs',
    'tf2_msgs': 'tf2_msgs',
    'ament_index_python': 'ament_index_python', 'matplotlib': 'python3-matplotlib',
    'PIL': 'python3-pil',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'numba': 'python3-numba', 'rosbags': 'python3-rosbags-pip',
    'ruamel': 'python3-ruamel.yaml', 'mcap': 'mcap-ros2-support', 'pandas': 'python3-pandas',
    'tqdm': 'python3-tqdm', 'dask': None,
}


def _imports():
    found = set()
    for pkg in ('moto_dynamics', 'moto_control', 'moto_sim_node'):
        for path in (REPO / pkg).rglob('*.py'):
            for node in ast.walk(ast.parse(path.read_text(), str(path))):
                if isinstance(node, ast.Import):
                    found.update(a.name.split('.')[0] for a in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    found.add(node.module.split('.')[0])
    return found - set(sys.stdlib_module_names) - {'moto_dynamics', 'moto_control',
                                                   'moto_sim_node'}


def test_every_import_is_declared_or_named():
    """Each third-party import has its rosdep key as exec_depend, or is named for pip."""
    text = (REPO / 'package.xml').read_text()
    declared = {e.text for e in ET.fromstring(text).iter('exec_depend')}
    readme = (REPO / 'README.md').read_text()
    imports = _imports()
    assert imports <= set(KEYS), f'no rosdep key looked up for {sorted(imports - set(KEYS))}'
    for module in sorted(imports):
        key = KEYS[module]
        if key is None:
            assert module in text and module in readme, module
        else:
            assert key in declared, (module, key)
