"""Messages decoded with their bag's own definition of their type, no message package.

A bag stores each connection's message definition beside its bytes (ROS 1: the
connection header's `message_definition`, dependencies after `MSG:` lines; ROS 2: MCAP's
schema, a recent sqlite3 bag's `message_definitions`). rosbags' type system (PyPI, pure
Python, no ROS) parses that text into a type and decodes the bytes with it, ROS 1
serialization or CDR alike. So a message kind the package has no ROS message package for
(the SubT Challenge's artifact reports: DARPA's `subt_ros/ArtifactReport`, map_analysis's
`map_analysis/ArtifactReport`) reads from any container through `Bag.raw_messages`, and
from a live topic the same way (rospy's `AnyMsg` gives the bytes and the publisher's
definition).

`MessageDecoder.decode(raw, fallback)` returns rosbags' message object (attributes as the
definition names them; `time` as `sec` and `nanosec`). `fallback` is a definition (msg
text) for a bag that holds none. One type store per (type, definition): two bags may
define the same type name differently.
"""

from typing import Dict, Optional, Tuple

from ..errors import FormatError, SubtScoringError
from . import RawMessage, needs_rosbags, one_line


def ros2_type_name(msgtype):
    """`pkg/msg/Type` for `pkg/Type` (ROS 1 spelling) or `pkg/msg/Type`."""
    parts = msgtype.strip().strip('/').split('/')
    if len(parts) == 2:
        return '%s/msg/%s' % tuple(parts)
    return '/'.join(parts)


class MessageDecoder:
    """Decodes `bags.RawMessage`s with their own definitions (rosbags' type system)."""

    def __init__(self):
        self._stores: Dict[Tuple[str, str, str], object] = {}

    def _store(self, msgtype, definition, fmt, where):
        key = (msgtype, definition, fmt)
        store = self._stores.get(key)
        if store is not None:
            return store
        try:
            from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore
        except ImportError as e:
            raise needs_rosbags(where, e) from None
        try:
            store = get_typestore(Stores.EMPTY)
            types = get_types_from_idl(definition) if fmt == 'idl' else \
                get_types_from_msg(definition, msgtype)
            store.register(types)
        except Exception as e:  # rosbags' parser on a definition it cannot read
            raise FormatError(where, 0, 'a message definition of %s rosbags can parse' % msgtype,
                              detail=one_line(e)) from None
        if msgtype not in store.fielddefs:
            raise FormatError(where, 0, 'a message definition of %s' % msgtype,
                              detail='it defines %s' % (', '.join(sorted(types)) or 'nothing'))
        self._stores[key] = store
        return store

    def decode(self, raw: RawMessage, fallback: Optional[str] = None):
        """The message as rosbags' object; FormatError naming the message when its
        definition is missing (and no `fallback`), unreadable, or its bytes do not fit it."""
        msgtype = ros2_type_name(raw.msgtype)
        definition, fmt = raw.definition, raw.definition_format
        if not definition.strip():
            if fallback is None:
                raise FormatError(raw.where(), 0, 'a bag holding the definition of %s'
                                  % raw.msgtype, detail='it holds none')
            definition, fmt = fallback, 'msg'
        store = self._store(msgtype, definition, fmt, raw.where())
        try:
            if raw.encoding == 'cdr':
                return store.deserialize_cdr(raw.data, msgtype)
            return store.deserialize_ros1(raw.data, msgtype)
        except SubtScoringError:
            raise
        except Exception as e:  # bytes that do not fit the definition
            raise FormatError(raw.where(), 0, '%s as its definition says' % raw.msgtype,
                              detail='its %d bytes do not decode: %s'
                              % (len(raw.data), one_line(e))) from None
