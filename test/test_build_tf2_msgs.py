"""
tf2_msgs in the venv: built by tools/build_tf2_msgs.py (``make venv``) with Jazzy's type hash.

The vendored ``TFMessage.msg`` must be Jazzy's (compared with rosbags' Jazzy type store, an
independent copy of the Jazzy definitions), the installed type description must carry Jazzy's
RIHS01 hash (the one ``ros2 topic info -v /tf`` reports on a Jazzy install), and the tool must
see the install as current, so ``make venv`` does not rebuild it each time. The build itself
runs in ``make venv``; the DDS round trip is test/test_sim_tf.py.
"""

from pathlib import Path
import sys

import pytest
from rosbags.typesys import get_typestore, Stores

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'tools'))
import build_tf2_msgs as tool  # noqa: E402,I100

JAZZY = get_typestore(Stores.ROS2_JAZZY)


def test_vendored_msg_is_jazzys():
    """vendor/tf2_msgs/msg/TFMessage.msg says what Jazzy's does, and only that."""
    text = (tool.SOURCE / 'msg' / 'TFMessage.msg').read_text()
    assert [ln.split() for ln in text.splitlines() if ln.strip()] == [
        ['geometry_msgs/TransformStamped[]', 'transforms']]
    fields = JAZZY.fielddefs['tf2_msgs/msg/TFMessage'][1]
    assert [name for name, _ in fields] == ['transforms']
    assert JAZZY.hash_rihs01('tf2_msgs/msg/TFMessage') == tool.JAZZY_TFMESSAGE_RIHS01


def test_venv_tf2_msgs_has_jazzys_type_hash_and_is_current():
    """The installed TFMessage type description carries Jazzy's hash; no rebuild is due."""
    found = tool.available(sys.executable)
    assert found is not None, 'tf2_msgs does not import: run make venv'
    prefix = Path(sys.prefix).resolve()
    if prefix not in found.parents:
        pytest.skip(f'tf2_msgs comes from {found} (a ROS install), not from this venv')
    assert tool.installed_hash(prefix) == tool.JAZZY_TFMESSAGE_RIHS01
    assert tool.up_to_date(prefix, sys.executable) == \
        'tf2_msgs already built from these sources'
    from tf2_msgs.msg import TFMessage
    assert TFMessage.get_fields_and_field_types() == {
        'transforms': 'sequence<geometry_msgs/TransformStamped>'}
