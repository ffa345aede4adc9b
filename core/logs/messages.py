"""Decoding a log's payloads: the protobuf messages of its message types.

:mod:`camplan.core.logs.reader` frames a log into messages without protobuf; this module
decodes them (the vision packets of both streams as the 2014 message, the referee and
tracker packets, and the envelopes that read a frame's camera or source without its
robots). It is imported only where payloads are decoded, so that a distribution built
from cached samples never loads protobuf.
"""

from __future__ import annotations

from google.protobuf.message import DecodeError

from camplan.core.logs.reader import (
    REFEREE,
    TRACKER,
    UNKNOWN,
    VISION_2010,
    VISION_2014,
    LogMessage,
    LogReader,
    Undecodable,
)
from camplan.resources import (
    ssl_envelope_pb2,
    ssl_referee_pb2,
    ssl_tracker_pb2,
    ssl_vision_legacy_pb2,
    ssl_vision_pb2,
)

_VISION = ssl_vision_pb2.SSL_WrapperPacket.FromString
_VISION_LEGACY = ssl_vision_legacy_pb2.SSL_WrapperPacket.FromString
REFEREE_MESSAGE = ssl_referee_pb2.Referee.FromString
_TRACKER = ssl_tracker_pb2.TrackerWrapperPacket.FromString


def legacy_field(old) -> ssl_vision_pb2.SSL_GeometryFieldSize:
    """A legacy (2010) field size as the 2014 message: the same lengths under the 2014
    names; the defense area (two quarter circles of ``defense_radius`` joined by a
    ``defense_stretch``) as its depth and width, marked rounded."""
    new = ssl_vision_pb2.SSL_GeometryFieldSize()
    for a, b in (("field_length", "field_length"), ("field_width", "field_width"),
                 ("boundary_width", "boundary_width"), ("goal_width", "goal_width"),
                 ("goal_depth", "goal_depth"), ("center_circle_radius", "center_circle_radius"),
                 ("line_width", "line_thickness"),
                 ("penalty_spot_from_field_line_dist", "goal_center_to_penalty_mark")):  # fmt: skip
        if old.HasField(a):
            setattr(new, b, getattr(old, a))
    if old.HasField("defense_radius"):
        new.penalty_area_depth = old.defense_radius
        new.penalty_area_width = 2 * old.defense_radius + max(old.defense_stretch, 0)
        new.camplan_legacy_rounded = True
    return new


def vision_2010(payload: bytes) -> ssl_vision_pb2.SSL_WrapperPacket:
    """A legacy (message type 2, VISION_2010) wrapper packet as the 2014 one: its
    detection frame is the same message; its geometry's field size is numbered otherwise
    (resources/ssl_vision_legacy.proto) and is converted (:func:`legacy_field`)."""
    old = _VISION_LEGACY(payload)
    new = ssl_vision_pb2.SSL_WrapperPacket()
    if old.HasField("detection"):
        new.detection.CopyFrom(old.detection)
    if old.HasField("geometry"):
        geo = new.geometry
        if old.geometry.HasField("field"):
            geo.field.CopyFrom(legacy_field(old.geometry.field))
        for c in old.geometry.calib:
            geo.calib.add().CopyFrom(c)
    return new


def vision_packet(payload: bytes, mtype: int) -> ssl_vision_pb2.SSL_WrapperPacket:
    """A vision packet of either stream as the 2014 message."""
    return vision_2010(payload) if mtype == VISION_2010 else _VISION(payload)


_DECODERS = {
    UNKNOWN: _VISION,
    VISION_2010: vision_2010,
    VISION_2014: _VISION,
    REFEREE: REFEREE_MESSAGE,
    TRACKER: _TRACKER,
}


def decode(msg: LogMessage):
    """The protobuf message of ``msg``, or None for a type camplan does not decode.

    Raises DecodeError for an undecodable payload.
    """
    fn = _DECODERS.get(msg.type)
    return None if fn is None else fn(msg.payload)


#: The envelopes (resources/ssl_envelope.proto): the camera of a detection frame, whether
#: a vision packet carries geometry, and the source of a tracker packet, without decoding
#: the robots (see camplan.core.logs.sampling: only the frames a sample needs are decoded).
VISION_HEAD = ssl_envelope_pb2.VisionEnvelope.FromString
TRACKER_HEAD = ssl_envelope_pb2.TrackerEnvelope.FromString


def decoded_messages(reader: LogReader):
    """(timestamp_ns, type, offset, decoded) for every message camplan reads.

    Undecodable payloads are counted and skipped; type 1 (unknown) is tried as a vision
    packet and silently dropped when it is not one.
    """
    und = Undecodable(reader)
    decoders = _DECODERS
    for ts, mtype, offset, payload in reader.frames():
        fn = decoders.get(mtype)
        if fn is None:
            continue
        try:
            pkt = fn(payload)
        except DecodeError:
            if und.bad(mtype, offset):
                break
            continue
        und.run = 0
        yield ts, mtype, offset, pkt
    und.finish()
