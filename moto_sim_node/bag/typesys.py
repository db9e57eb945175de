"""
Message types of the bag tools: the Jazzy type store, ``.msg`` definitions and RIHS01 hashes.

:func:`message_definition` gives a type's ``.msg`` definition and its RIHS01 type hash (from
the installed ``share/`` directories); :func:`register_bag_types` adds a bag's own
definitions to the type store; :func:`header_stamp_ns` reads ``header.stamp`` straight from
CDR bytes.

Plain Python on rosbags and mcap, no rclpy. Time is integer nanoseconds.
"""

import functools
import importlib
import os
from pathlib import Path
import re
import struct
import sys

from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import get_types_from_msg, get_typestore, Stores, TypesysError

from .errors import BagError

__all__ = ['has_header', 'header_stamp_ns', 'import_msg_class', 'message_definition',
           'register_bag_types', 'typestore']


_UNKNOWN_TYPE = re.compile(r"[Tt]ype '([^']+)' is unknown")


@functools.lru_cache(maxsize=1)
def typestore():
    """Return the shared rosbags type store for Jazzy (extended by :func:`message_definition`)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _share_dirs():
    """Yield the ``share`` directories to search for ``.msg`` files."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    seen = set()
    for prefix in prefixes:
        share = Path(prefix) / 'share'
        if share not in seen and share.is_dir():
            seen.add(share)
            yield share


def _load_msg_file(msgtype):
    """Return the text of ``share/<pkg>/msg/<Name>.msg`` for ``msgtype``, or None."""
    parts = msgtype.split('/')
    if len(parts) != 3:
        return None
    pkg, kind, name = parts
    for share in _share_dirs():
        path = share / pkg / kind / f'{name}.msg'
        if path.is_file():
            return path.read_text(encoding='utf-8')
    return None


def message_definition(msgtype):
    """
    Return ``(msgdef, rihs01)``: the concatenated ``.msg`` definition and the RIHS01 hash.

    Types come from rosbags' Jazzy type store; a type it does not know is loaded, with its
    dependencies, from ``share/<pkg>/msg/*.msg`` under ``AMENT_PREFIX_PATH`` and the Python
    prefix, and registered.

    :param msgtype: type name such as ``sensor_msgs/msg/Imu``
    :raises BagError: the type, or one it uses, has no definition anywhere
    """
    store = typestore()
    for _ in range(64):
        try:
            msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
            return msgdef, store.hash_rihs01(msgtype)
        except (KeyError, TypesysError) as err:
            found = _UNKNOWN_TYPE.search(str(err))
            missing = found.group(1) if found else (str(err.args[0]) if err.args else msgtype)
        text = _load_msg_file(missing)
        if text is None:
            raise BagError(
                f'unknown message type {missing!r}: not in the Jazzy type store and no '
                f'.msg file under AMENT_PREFIX_PATH/share or {sys.prefix}/share') from None
        try:
            store.register(get_types_from_msg(text, missing))
        except Exception as err:  # noqa: B902 - any parser failure means "unusable"
            raise BagError(f'message type {missing!r}: its .msg file does not parse '
                           f'({err})') from None
    raise BagError(f'message type {msgtype!r}: too many nested unknown types')


def register_bag_types(connections):
    """
    Register the definitions embedded in a bag's connections with :func:`typestore`.

    :param connections: rosbags connections of an open reader
    :returns: ``{msgtype: reason}`` for the types that have no usable definition
    """
    store = typestore()
    unknown = {}
    for conn in connections:
        if conn.msgtype in store.fielddefs or conn.msgtype in unknown:
            continue
        if conn.msgdef.format == MessageDefinitionFormat.MSG and conn.msgdef.data.strip():
            try:
                store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
                continue
            except Exception as err:  # noqa: B902 - any parser failure means "unusable"
                unknown[conn.msgtype] = f'its embedded definition does not parse ({err})'
                continue
        try:
            message_definition(conn.msgtype)
        except BagError as err:
            unknown[conn.msgtype] = str(err)
    return unknown


def import_msg_class(msgtype):
    """
    Return the generated Python class of ``pkg/msg/Name``.

    :param msgtype: type name
    :raises ImportError: the package or the type is not installed
    """
    parts = msgtype.split('/')
    if len(parts) != 3:
        raise ImportError(f'{msgtype!r} is not a pkg/msg/Name type name')
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except AttributeError as err:
        raise ImportError(str(err)) from None


def has_header(msgtype):
    """
    Return True if the first field of ``msgtype`` is a ``std_msgs/msg/Header``.

    :param msgtype: type name known to :func:`typestore`
    """
    fielddefs = typestore().fielddefs.get(msgtype)
    if not fielddefs or not fielddefs[1]:
        return False
    name, (_, ref) = fielddefs[1][0]
    return name == 'header' and ref == 'std_msgs/msg/Header'


def header_stamp_ns(data):
    """
    Return ``header.stamp`` [ns] of a CDR message whose first field is a std_msgs/Header.

    :param data: serialized message (4-byte encapsulation header, then the payload)
    :returns: the stamp in nanoseconds, or None if ``data`` is too short
    """
    if len(data) < 12:
        return None
    fmt = '<iI' if data[1] & 1 else '>iI'
    sec, nanosec = struct.unpack_from(fmt, data, 4)
    return sec * 1_000_000_000 + nanosec
