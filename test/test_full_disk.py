"""
A full disk while recording (fault case 6): the recorder stops cleanly and keeps what it wrote.

- In-process, :class:`moto_sim_node.bag.writer.BagWriter` over a file whose disk fills up (a fake
  file object that writes what fits, then raises ENOSPC, as a real disk does): the writer
  raises :class:`~moto_sim_node.bag.errors.BagWriteError`, keeps the complete chunks, and
  ``close()`` writes the summary and ``metadata.yaml`` counting them; when not even the summary
  fits, ``metadata.yaml`` is still written and ``recover_bag`` reads the file.
- As a user runs it: ``bag_recorder`` on a 2 MiB tmpfs (needs root to mount; skipped
  otherwise), flooded until the disk is full: one line, exit 1, no traceback, a closed bag
  that reads back, and ``--recover`` still works. The mount is removed at the end.
"""

import errno
import os
from pathlib import Path
import shutil
import signal
import subprocess
import tempfile

from helpers.ros import RosNode, run_tool, start_tool, wait_for
from mcap.reader import make_reader
from moto_sim_node.bag.errors import BagWriteError
from moto_sim_node.bag.reader import open_reader, recover_bag
from moto_sim_node.bag.writer import BagWriter
import pytest
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
import yaml

ENOSPC = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


class FullDisk:
    """A file on a disk with ``room`` bytes left: writes what fits, then raises ENOSPC."""

    def __init__(self, raw, room):
        self.raw = raw
        self.capacity = raw.tell() + room
        self.refuse_all = False      # after the first ENOSPC: nothing fits any more

    def write(self, data):
        room = self.capacity - self.raw.tell()
        if room <= 0 or self.refuse_all:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self.raw.write(bytes(data[:room]))

    def __getattr__(self, name):
        return getattr(self.raw, name)


def _writer(path, chunk_size=4096):
    w = BagWriter(path, chunk_size=chunk_size)
    w.create()
    conn = w.add_connection('/data', 'std_msgs/msg/String', msgdef='string data',
                            rihs01='RIHS01_' + '0' * 64)
    return w, conn


def _cdr(i, size=300):
    text = (f'{i:06d}' * (size // 6 + 1))[:size].encode()
    return b'\x00\x01\x00\x00' + (len(text) + 1).to_bytes(4, 'little') + text + b'\x00'


def _fill(writer, conn):
    """Write until the disk is full; return how many writes were accepted."""
    for i in range(100_000):
        try:
            writer.write(conn, 1_000_000_000 + i * 1_000_000, _cdr(i))
        except BagWriteError as err:
            assert 'No space left on device' in str(err)
            return i
    raise AssertionError('the disk never filled')


def _metadata(bag):
    return yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_full_disk_keeps_the_complete_chunks_and_closes_with_a_summary(tmp_path):
    bag = tmp_path / 'bag'
    writer, conn = _writer(bag)
    storage = writer._storage
    storage.bio.raw = FullDisk(storage.bio.raw, room=40_000)
    accepted = _fill(writer, conn)
    kept = writer.message_count
    assert 0 < kept < accepted                 # the chunk that failed is dropped, no more
    with pytest.raises(BagWriteError):   # later writes are refused, not half-done
        writer.write(conn, 5_000_000_000, _cdr(0))
    writer.close()                             # the summary fits in the space freed
    meta = _metadata(bag)
    assert meta['message_count'] == kept
    reader = open_reader(bag)
    try:
        assert reader.message_count == kept
        assert sum(1 for _ in reader.messages()) == kept
    finally:
        reader.close()
    with open(bag / 'bag_0.mcap', 'rb') as f:  # an independent reader, through the summary
        summary = make_reader(f).get_summary()
        assert summary.statistics.message_count == kept


def test_no_room_for_the_summary_still_writes_metadata_and_recovers(tmp_path):
    bag = tmp_path / 'bag'
    writer, conn = _writer(bag)
    disk = writer._storage.bio.raw = FullDisk(writer._storage.bio.raw, room=40_000)
    _fill(writer, conn)
    kept = writer.message_count
    disk.refuse_all = True
    with pytest.raises(BagWriteError, match='summary of bag_0.mcap not written.*--recover'):
        writer.close()
    assert _metadata(bag)['message_count'] == kept
    dst, counts, _ = recover_bag(bag, tmp_path / 'recovered')
    assert counts == {'/data': kept}
    assert _metadata(dst)['message_count'] == kept


@pytest.fixture
def small_disk():
    """Mount a 2 MiB tmpfs (root only); unmount it at the end."""
    root = Path(tempfile.mkdtemp(prefix='moto_full_disk_'))
    mounted = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=2M', 'tmpfs', str(root)],
                             capture_output=True, text=True)
    if mounted.returncode != 0:
        root.rmdir()
        pytest.skip(f'cannot mount a small tmpfs here: {mounted.stderr.strip()}')
    try:
        yield root
    finally:
        subprocess.run(['umount', '-l', str(root)], check=False)
        root.rmdir()


@pytest.mark.timeout(120)
def test_recorder_on_a_full_disk_stops_in_one_line_and_closes_the_bag(small_disk, tmp_path):
    bag = small_disk / 'bag'
    log = tmp_path / 'recorder.log'
    proc = start_tool('bag_recorder', '-o', bag, '/big', '--status-period', '0', log=log)
    ros = RosNode('flood')
    try:
        pub = ros.node.create_publisher(JointState, '/big', 1000)
        assert wait_for(lambda: pub.get_subscription_count() >= 1, 30.0)
        msg = JointState()
        msg.name = ['steering']
        msg.position = [0.5] * 8000              # 64 kB a message: the disk is full at ~30
        for i in range(200):
            if proc.poll() is not None:
                break
            msg.header.stamp.sec = i
            pub.publish(msg)
            # paced by the acknowledgements, briefly: a message whose ack waits for the
            # writer's next heartbeat (about every 3 s) is repaired meanwhile, in order
            pub.wait_for_all_acked(Duration(seconds=0.05))
        code = proc.wait(timeout=60)
    finally:
        ros.close()
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
    text = log.read_text()
    assert code == 1, text
    assert 'Traceback' not in text, text
    errors = [ln for ln in text.splitlines() if 'error' in ln.lower()]
    assert len(errors) == 1 and errors[0].startswith('bag_recorder: error: recording stopped')
    assert 'No space left on device' in errors[0] and 'summary and metadata.yaml written' in \
        errors[0], text
    kept = _metadata(bag)['message_count']
    assert kept > 0
    reader = open_reader(bag)      # closed: readable through its summary
    try:
        assert sum(1 for _ in reader.messages()) == kept
    finally:
        reader.close()
    result = run_tool('bag_recorder', '--recover', bag, '-o', tmp_path / 'recovered')
    assert result.returncode == 0, result.stderr
    assert _metadata(tmp_path / 'recovered')['message_count'] == kept
    shutil.rmtree(bag)
