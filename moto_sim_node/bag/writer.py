"""
Write a Jazzy rosbag2 directory (metadata version 9, MCAP storage) for the recorder.

:class:`BagWriter` writes with rosbags' MCAP storage writer and adds what rosbags' own
``Writer`` lacks for a recorder: a configurable chunk size, a chunk flush on demand (so a
killed recorder loses only the chunk in memory), splitting into several ``<bag>_<i>.mcap``
files by size or duration, and the ``topic_type_hash`` channel metadata that Jazzy's rosbag2
MCAP plugin writes and reads.

Plain Python on rosbags and mcap, no rclpy. Time is integer nanoseconds.
"""

from collections import defaultdict
from dataclasses import dataclass, field
import errno
from io import BytesIO
import os
from pathlib import Path

from rosbags.interfaces import Connection, ConnectionExtRosbag2, MessageDefinition
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import Channel, McapWriter, PendingChunk, write_channel
from rosbags.rosbag2.storage_mcap import write_string
import yaml

from .errors import BagError, BagWriteError
from .metadata import INT64_MAX, JAZZY_METADATA_VERSION

__all__ = ['BagWriter', 'FileStats', 'MIN_CHUNK', 'ROSBAGS_MAX_CHUNK']


#: Largest chunk rosbags' MCAP writer builds before it closes one by itself [byte].
ROSBAGS_MAX_CHUNK = 2 ** 20
#: Smallest accepted chunk size [byte].
MIN_CHUNK = 1024
#: the metadata's YAML emitter: libyaml's where PyYAML has it
_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


class _FileSink:
    """
    Unbuffered writes to an MCAP file that either complete or raise, at a known offset.

    rosbags' writer writes through a BufferedWriter, whose buffer cannot be dropped after a
    failed write (closing it writes again, and fails again). Chunks are written a record at a
    time (a chunk is one record of up to 1 MiB), so unbuffered writes cost a few system calls
    per chunk. After a failed write the file is truncated back to the end of the last
    complete chunk (:meth:`_McapStorage.rollback`).

    :param raw: the file, an unbuffered ``io.FileIO`` open for writing
    """

    def __init__(self, raw):
        self.raw = raw
        self._pos = raw.tell()

    def write(self, data):
        view = memoryview(data).cast('B')
        done = 0
        while done < len(view):
            n = self.raw.write(view[done:])
            if not n:
                raise OSError(errno.EIO, 'short write')
            done += n
        self._pos += done
        return done

    def tell(self):
        return self._pos

    def flush(self):
        """Do nothing: every write went to the OS already."""

    def truncate(self, offset):
        """Cut the file back to ``offset`` bytes and write from there on."""
        self.raw.truncate(offset)
        self.raw.seek(offset)
        self._pos = offset

    @property
    def closed(self):
        return self.raw.closed

    def close(self):
        self.raw.close()


class _McapStorage(McapWriter):
    """
    rosbags' MCAP storage with a configurable chunk size, flushed chunks and type hashes.

    It relies on attributes of rosbags 0.11's ``McapWriter`` (``chunk``, ``channels``,
    ``schemas``, ``channel_stats``, ``bio``) and on its record writers; requirements.txt pins
    rosbags, and test/test_bag_io.py reads every variant back with mcap's reader.
    """

    chunk_size = ROSBAGS_MAX_CHUNK

    def __init__(self, path, compression):
        """Open the file as rosbags does, then write it unbuffered (:class:`_FileSink`)."""
        super().__init__(path, compression)
        self.bio.flush()
        self.bio = _FileSink(self.bio.detach())
        self._commit()

    def _commit(self):
        """Remember the state after the last complete chunk (what a rollback returns to)."""
        self.committed = (self.bio.tell(), len(self.chunks), dict(self.channel_stats),
                          self.message_start_time, self.message_end_time)

    def rollback(self):
        """Drop the chunk that failed: truncate to the last complete chunk, forget its messages."""
        offset, n_chunks, stats, start, end = self.committed
        if not self.bio.closed:
            self.bio.truncate(offset)
        del self.chunks[n_chunks:]
        for cid in self.channel_stats:
            self.channel_stats[cid] = stats.get(cid, 0)
        self.message_start_time, self.message_end_time = start, end
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))

    def close(self, version, metadata):
        """
        Write the summary and footer; on a write error leave the file as a readable unclosed one.

        :raises OSError: the summary could not be written (the file ends with its last complete
            chunk: ``bag_recorder --recover`` reads it)
        """
        try:
            super().close(version, metadata)
        except OSError:
            self.rollback()
            self.bio.close()
            raise

    def add_connection(self, connection, offered_qos_profiles):
        """
        Add a channel with the metadata that Jazzy's MCAP plugin writes.

        rosbags writes ``offered_qos_profiles`` only; rosbag2 (Jazzy) also writes and reads
        ``topic_type_hash``.

        :param connection: rosbags connection
        :param offered_qos_profiles: QoS profiles as a YAML string
        """
        metadata = BytesIO()
        write_string(metadata, 'offered_qos_profiles')
        write_string(metadata, offered_qos_profiles)
        write_string(metadata, 'topic_type_hash')
        write_string(metadata, connection.digest)
        channel = Channel(connection.id, connection.msgtype, connection.topic,
                          connection.ext.serialization_format, metadata.getvalue())
        self.channels.append(channel)
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, channel, self.schemas)

    def write(self, connection, timestamp, data):
        """
        Write one message; close the chunk once it holds ``chunk_size`` bytes.

        :param connection: rosbags connection
        :param timestamp: log time [ns]
        :param data: serialized message
        """
        super().write(connection, timestamp, data)
        if self.chunk.bio.tell() >= self.chunk_size:
            self.close_chunk()

    def close_chunk(self):
        """
        Write the pending chunk and its message indexes (straight to the OS).

        :raises OSError: the write failed; the chunk's messages are dropped and the file is cut
            back to the previous chunk (:meth:`rollback`)
        """
        try:
            super().close_chunk()
        except OSError:
            self.rollback()
            raise
        self._commit()

    @property
    def pending_messages(self):
        """Return the number of messages in the chunk still in memory."""
        return sum(len(v) for v in self.chunk.msgs.values())

    @property
    def size(self):
        """Return the file size so far plus the chunk in memory [byte]."""
        return self.bio.tell() + self.chunk.bio.tell()


@dataclass
class FileStats:
    """Per-file statistics of a bag being written (rosbag2 ``files`` entries)."""

    path: str                                  #: file name inside the bag directory
    start: int = INT64_MAX                    #: first log time [ns]
    end: int = 0                               #: last log time [ns]
    count: int = 0                             #: messages
    counts: dict = field(default_factory=dict)  #: messages per connection id


class BagWriter:
    """
    Write a Jazzy rosbag2 directory with MCAP storage, through rosbags' MCAP storage writer.

    The interface follows ``rosbags.rosbag2.Writer`` (``create`` for its ``open``,
    ``add_connection``, ``write``, ``close``).
    Chunks are built in memory, at most :data:`ROSBAGS_MAX_CHUNK` bytes (rosbags' own limit),
    and each closed chunk is flushed to the OS at once, so a SIGKILL loses the open chunk only.
    Memory stays flat: apart from the open chunk, the writer keeps one small index entry per
    chunk for the summary.

    :param path: bag directory to create; it must not exist
    :param chunk_size: uncompressed chunk size [byte], :data:`MIN_CHUNK` to
        :data:`ROSBAGS_MAX_CHUNK`
    :param compression: ``'none'`` or ``'zstd'`` (zstd-compressed chunks, MCAP storage
        compression)
    :param max_file_size: split to a new file after this many bytes [byte]; 0 never
    :param max_file_duration: split to a new file after this much log time [ns]; 0 never
    """

    def __init__(self, path, *, chunk_size=ROSBAGS_MAX_CHUNK, compression='none',
                 max_file_size=0, max_file_duration=0):
        self.path = Path(path)
        if not MIN_CHUNK <= int(chunk_size) <= ROSBAGS_MAX_CHUNK:
            raise BagError(f'chunk_size {chunk_size} is outside [{MIN_CHUNK}, '
                           f'{ROSBAGS_MAX_CHUNK}] bytes')
        if compression not in ('none', 'zstd'):
            raise BagError(f"compression {compression!r} is not 'none' or 'zstd'")
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.max_file_size = int(max_file_size)
        self.max_file_duration = int(max_file_duration)
        self.connections = []
        self.custom_data = {}
        self.files = []
        self.error = ''             #: the write error that stopped the writer, if any
        self._storage = None
        self._closed = False
        self._dumped_qos = {}

    # -- life cycle ---------------------------------------------------------------------------

    def create(self):
        """Create the bag directory and its first storage file."""
        if self.path.exists():
            raise BagError(f'{self.path} exists already; the recorder never overwrites a bag')
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except OSError as err:
            raise BagError(f'cannot create bag directory {self.path}: {err.strerror}') from None
        try:
            self._open_file()
        except OSError as err:
            raise BagWriteError(f'cannot create the bag file in {self.path}: '
                                f'{err.strerror or err}') from None

    def _open_file(self):
        """Start ``<bag>_<i>.mcap`` and register every known connection in it."""
        stem = f'{self.path.name}_{len(self.files)}'
        # rosbags' McapWriter always creates <dir>/<dir.name>.mcap; create it in a scratch
        # directory named after the file and move it in place (the open handle stays valid).
        scratch = self.path / stem
        scratch.mkdir()
        mode = CompressionMode.STORAGE if self.compression == 'zstd' else CompressionMode.NONE
        storage = _McapStorage(scratch, mode)
        target = self.path / f'{stem}.mcap'
        os.replace(storage.path, target)
        scratch.rmdir()
        storage.path = target
        storage.chunk_size = self.chunk_size
        self._storage = storage
        self.files.append(FileStats(target.name))
        types = set()
        for conn in self.connections:
            if conn.msgtype not in types:
                storage.add_msgtype(conn)
                types.add(conn.msgtype)
            storage.add_connection(conn, self._dumped_qos[conn.id])

    def add_connection(self, topic, msgtype, *, msgdef, rihs01, offered_qos_profiles=(),
                       serialization_format='cdr'):
        """
        Add a topic and return its connection.

        :param topic: topic name
        :param msgtype: type name, ``pkg/msg/Name``
        :param msgdef: concatenated ``.msg`` definition (see :func:`message_definition`)
        :param rihs01: type description hash, ``RIHS01_<hex>``
        :param offered_qos_profiles: rosbags ``Qos`` of the topic's publishers
        :param serialization_format: ``cdr``
        """
        if self._storage is None:
            raise BagError('bag is not open')
        conn = Connection(
            id=len(self.connections) + 1, topic=topic, msgtype=msgtype,
            msgdef=MessageDefinition(MessageDefinitionFormat.MSG, msgdef), digest=rihs01,
            msgcount=0,
            ext=ConnectionExtRosbag2(serialization_format=serialization_format,
                                     offered_qos_profiles=list(offered_qos_profiles)),
            owner=self)
        self._dumped_qos[conn.id] = self._dump_yaml(
            dump_qos_v9(list(offered_qos_profiles))).strip()
        if all(c.msgtype != msgtype for c in self.connections):
            self._storage.add_msgtype(conn)
        self._storage.add_connection(conn, self._dumped_qos[conn.id])
        self.connections.append(conn)
        return conn

    def write(self, connection, timestamp, data):
        """
        Write one serialized message.

        :param connection: a connection returned by :meth:`add_connection`
        :param timestamp: log time [ns]
        :param data: serialized (CDR) message
        :raises BagWriteError: a write failed (e.g. ENOSPC); the bag keeps the complete chunks
            written before, and :meth:`close` still writes what it can
        """
        if self.error:
            raise BagWriteError(self.error)
        stats = self.files[-1]
        try:
            if stats.count and (
                    (self.max_file_size and self._storage.size >= self.max_file_size)
                    or (self.max_file_duration
                        and timestamp - stats.start >= self.max_file_duration)):
                self._close_file(self._storage)
                self._storage = None
                self._open_file()
                stats = self.files[-1]
            self._storage.write(connection, timestamp, data)
        except OSError as err:
            self._failed(err)
        stats.count += 1
        stats.counts[connection.id] = stats.counts.get(connection.id, 0) + 1
        stats.start = min(stats.start, timestamp)
        stats.end = max(stats.end, timestamp)

    def flush_chunk(self):
        """
        Close the chunk in memory, if it holds messages, and flush it to the OS.

        :returns: the number of messages flushed
        :raises BagWriteError: the write failed (see :meth:`write`)
        """
        pending = self._storage.pending_messages if self._storage and not self.error else 0
        if pending:
            try:
                self._storage.close_chunk()
            except OSError as err:
                self._failed(err)
        return pending

    def _failed(self, err):
        """Record a write error, keep the counts of what is complete on disk, raise."""
        storage = self._storage
        name = self.files[-1].path if self.files else self.path.name
        if storage is not None:
            _, _, counts, start, end = storage.committed
            stats = self.files[-1]
            stats.counts = {cid: n for cid, n in counts.items() if n}
            stats.count = sum(stats.counts.values())
            stats.start, stats.end = start, end
        self.error = f'cannot write {self.path / name}: {err.strerror or err}'
        raise BagWriteError(self.error) from None

    def close(self):
        """
        Finish the open file (summary, footer) and write ``metadata.yaml``.

        After a write error it writes what it can: the summary of the complete chunks and
        ``metadata.yaml`` counting the messages in them.

        :raises BagWriteError: the summary or ``metadata.yaml`` could not be written (the
            message says which; ``bag_recorder --recover`` reads a file without summary)
        """
        if self._closed:
            return
        self._closed = True
        storage, self._storage = self._storage, None
        problems = []
        summary_lost = ''
        if storage is not None and storage.bio.closed:   # its summary failed at a split
            summary_lost = self.error
        elif storage is not None:
            try:
                self._close_file(storage)
            except OSError as err:
                summary_lost = err.strerror or str(err)
        if summary_lost:
            problems.append(f'summary of {storage.path.name} not written ({summary_lost}); '
                            f'bag_recorder --recover {self.path} rewrites it')
        text = self._dump_yaml({'rosbag2_bagfile_information': self._metadata(self.files)})
        tmp = self.path / 'metadata.yaml.tmp'
        try:
            tmp.write_text(text, encoding='utf-8')
            tmp.replace(self.path / 'metadata.yaml')
        except OSError as err:
            tmp.unlink(missing_ok=True)
            problems.append(f'metadata.yaml not written ({err.strerror or err})')
        if problems:
            raise BagWriteError('; '.join(problems))

    def abort(self):
        """Close the open file without summary or metadata."""
        storage, self._storage = self._storage, None
        if storage is not None:
            storage.abort()

    # -- statistics ---------------------------------------------------------------------------

    @property
    def message_count(self):
        """Return the number of messages written."""
        return sum(f.count for f in self.files)

    def counts(self):
        """Return ``{topic: messages written}``."""
        out = {c.topic: 0 for c in self.connections}
        by_id = {c.id: c.topic for c in self.connections}
        for stats in self.files:
            for cid, n in stats.counts.items():
                out[by_id[cid]] += n
        return out

    @property
    def bytes_written(self):
        """Return the bytes in closed files plus the open one, including the chunk in memory."""
        closed = sum((self.path / f.path).stat().st_size for f in self.files[:-1])
        return closed + (self._storage.size if self._storage else 0)

    # -- metadata -----------------------------------------------------------------------------

    @staticmethod
    def _dump_yaml(data):
        # PyYAML's libyaml emitter: the bytes ruamel's safe dumper wrote (sorted keys, block
        # style), ~12x faster; the metadata is rewritten while recording and at close
        return yaml.dump(data, Dumper=_DUMPER, default_flow_style=False, width=4096,
                         allow_unicode=True)

    def _metadata(self, files):
        """Return the rosbag2 v9 ``rosbag2_bagfile_information`` for ``files``."""
        counts = {}
        for stats in files:
            for cid, n in stats.counts.items():
                counts[cid] = counts.get(cid, 0) + n
        used = [f for f in files if f.count]
        start = min((f.start for f in used), default=0)
        end = max((f.end for f in used), default=0)
        duration = max(0, end - start)
        total = sum(f.count for f in files)
        return {
            'version': JAZZY_METADATA_VERSION,
            'storage_identifier': 'mcap',
            'relative_file_paths': [f.path for f in files],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': c.topic,
                        'type': c.msgtype,
                        'serialization_format': c.ext.serialization_format,
                        'offered_qos_profiles': dump_qos_v9(c.ext.offered_qos_profiles),
                        'type_description_hash': c.digest,
                    },
                    'message_count': counts.get(c.id, 0),
                }
                for c in self.connections
            ],
            'compression_format': '',
            'compression_mode': '',
            'files': [
                {
                    'path': f.path,
                    'starting_time': {'nanoseconds_since_epoch': f.start if f.count else 0},
                    'duration': {'nanoseconds': max(0, f.end - f.start) if f.count else 0},
                    'message_count': f.count,
                }
                for f in files
            ],
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': 'jazzy',
        }

    def _close_file(self, storage):
        """Finish ``storage``, embedding its rosbag2 metadata as MCAP metadata record."""
        text = self._dump_yaml(self._metadata([self.files[-1]])).strip()
        storage.close(JAZZY_METADATA_VERSION, text)
