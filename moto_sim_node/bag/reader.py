"""
Read a bag: open it with rosbags, iterate raw messages, recover a killed recorder's bag.

:func:`open_reader` opens a bag (MCAP or sqlite3) with rosbags and turns every failure into a
:class:`~moto_sim_node.bag.errors.BagError` that names the problem. :func:`recover_bag`
rewrites the complete chunks of a bag whose recorder was killed (no summary, no
``metadata.yaml``) into a new, closed bag. It reads with ``mcap``'s stream reader,
independently of the writer.

Plain Python on rosbags and mcap, no rclpy. Time is integer nanoseconds.
"""

from pathlib import Path
import struct

from rosbags.rosbag2 import Reader, ReaderError
from rosbags.rosbag2.metadata import parse_qos

from .errors import BagError
from .typesys import message_definition
from .writer import BagWriter, ROSBAGS_MAX_CHUNK

__all__ = ['iter_raw', 'open_reader', 'recover_bag']


def open_reader(path):
    """
    Open a rosbag2 bag (directory with ``metadata.yaml``, or one ``.mcap`` / ``.db3`` file).

    :param path: bag directory or storage file
    :returns: an open ``rosbags.rosbag2.Reader``; close it when done
    :raises BagError: the bag is missing, was never closed, or a file is corrupt or truncated
    """
    path = Path(path)
    if not path.exists():
        raise BagError(f'bag not found: {path} does not exist')
    if path.is_dir() and not (path / 'metadata.yaml').exists():
        if any(path.glob('*.mcap')):
            raise BagError(
                f'{path} has no metadata.yaml: its recorder did not close it (killed?). '
                f'Recover the complete chunks with: bag_recorder --recover {path}')
        raise BagError(f'{path} is not a rosbag2 directory (no metadata.yaml)')
    try:
        reader = Reader(path)
        reader.open()
    except (ReaderError, OSError, KeyError, ValueError, TypeError) as err:
        raise BagError(f'cannot read bag {path}: corrupt or truncated ({err})') from None
    return reader


def iter_raw(reader, connections=None, start=None):
    """
    Yield ``(connection, log_time_ns, raw)`` in log-time order, as BagError on corruption.

    :param reader: reader from :func:`open_reader`
    :param connections: connections to read; None for all (an empty list reads nothing)
    :param start: first log time to read [ns]; None from the start
    """
    if connections is not None and not connections:
        return
    try:
        yield from reader.messages(connections=connections or (), start=start)
    except (ReaderError, OSError, struct.error, ValueError, KeyError) as err:
        raise BagError(f'cannot read bag {reader.path}: corrupt or truncated ({err})') from None


def _mcap_records(path, problems):
    """Yield the complete records of an MCAP file; note where a broken tail stopped it."""
    from mcap.stream_reader import StreamReader

    with open(path, 'rb') as stream:
        try:
            yield from StreamReader(stream).records
        except Exception as err:  # noqa: B902 - a killed file ends in a broken record
            problems.append(f'{path.name}: stopped at a broken record ({type(err).__name__}); '
                            'everything before it was kept')


def recover_bag(src, dst=None, *, chunk_size=ROSBAGS_MAX_CHUNK):
    """
    Rewrite what is readable of a bag that was not closed into a new, closed bag.

    Streams every ``*.mcap`` file of ``src`` through ``mcap``'s stream reader (no summary
    needed; schemas and channels come before their messages), keeps each complete chunk, and
    writes the messages to ``dst`` with :class:`BagWriter`.

    :param src: bag directory left by a killed recorder
    :param dst: new bag directory; default ``<src>_recovered``
    :param chunk_size: chunk size of the new bag [byte]
    :returns: ``(dst, {topic: messages recovered}, [problems])``
    :raises BagError: ``src`` has no MCAP file, or ``dst`` exists
    """
    from mcap.records import Channel as McapChannel, Message, Schema

    src = Path(src)
    dst = Path(dst) if dst else src.with_name(src.name + '_recovered')
    files = sorted(src.glob('*.mcap')) if src.is_dir() else [src]
    if not files or not all(f.is_file() for f in files):
        raise BagError(f'nothing to recover: no .mcap file in {src}')
    writer = BagWriter(dst, chunk_size=chunk_size)
    writer.create()
    conns = {}
    problems = []
    try:
        for path in files:
            schemas, channels = {}, {}
            for record in _mcap_records(path, problems):
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, McapChannel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    schema = schemas.get(channel.schema_id)
                    key = (channel.topic, schema.name if schema else '')
                    if key not in conns:
                        conns[key] = _recovered_connection(writer, channel, schema)
                    writer.write(conns[key], record.log_time, record.data)
        writer.custom_data['recovered_from'] = str(src)
        writer.close()
    except BaseException:
        writer.abort()
        raise
    return dst, writer.counts(), problems


def _recovered_connection(writer, channel, schema):
    """Add the connection of an MCAP channel (and its schema) to ``writer``."""
    msgtype = schema.name if schema else ''
    rihs01 = channel.metadata.get('topic_type_hash', '')
    if not rihs01:
        try:
            _, rihs01 = message_definition(msgtype)
        except BagError:
            rihs01 = 'RIHS01_' + '0' * 64
    return writer.add_connection(
        channel.topic, msgtype, msgdef=schema.data.decode() if schema else '', rihs01=rihs01,
        offered_qos_profiles=parse_qos(channel.metadata.get('offered_qos_profiles', '')),
        serialization_format=channel.message_encoding)
