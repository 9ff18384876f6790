"""A client of the Foxglove WebSocket protocol (``foxglove.websocket.v1``, ``foxglove.sdk.v1``), for the live view's
tests and benchmark: it speaks the protocol as Foxglove does, with the ``websockets`` package,
and decodes each message with the schema its channel advertised (JSON, or protobuf through the
advertised ``FileDescriptorSet`` and the ``protobuf`` package), nothing of the engine's own.

Needs the development pins of ``requirements-dev.txt`` (``websockets``, ``protobuf``).
"""

from __future__ import annotations

import asyncio
import base64
import json
import struct
import time
from dataclasses import dataclass, field
from typing import Any

# The protocol's name until 2025, and its name in the current SDK's server (the same messages:
# advertisements with their schemas inline); the SDK accepts only the second. Not
# `foxglove.sdk.v1.1`, whose advertisements point into a schema table instead.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
# The binary opcode of a message on a subscribed channel (the protocol's spec).
MESSAGE_DATA = 0x01


@dataclass
class Received:
    """One decoded message.

    Parameters
    ----------
    topic : str
        Its channel's topic.
    log_time_ns : int
        The server's log time (ns since the epoch).
    decoded_ns : int
        CLOCK_MONOTONIC when it was decoded (ns).
    message : Any
        The message: a dict (JSON) or a protobuf message.
    """

    topic: str
    log_time_ns: int
    decoded_ns: int
    message: Any


@dataclass
class Session:
    """What a connection saw.

    Parameters
    ----------
    subprotocol : str
        The subprotocol the server chose.
    server_info : dict
        The server's ``serverInfo``.
    channels : dict
        The advertised channels by id.
    messages : list of Received
        The decoded messages, in order.
    """

    subprotocol: str = ""
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    messages: list[Received] = field(default_factory=list)

    def on(self, topic: str) -> list[Received]:
        """The messages of one topic.

        Parameters
        ----------
        topic : str
            The channel's topic.

        Returns
        -------
        list of Received
            Its messages, in order.
        """
        return [m for m in self.messages if m.topic == topic]


def protobuf_class(schema_name: str, schema_b64: str) -> Any:
    """The message class of a protobuf schema as the protocol advertises it.

    Parameters
    ----------
    schema_name : str
        The message's full name (``foxglove.SceneUpdate``).
    schema_b64 : str
        The base64 ``FileDescriptorSet`` of the advertisement.

    Returns
    -------
    type
        The message class (its ``FromString`` decodes).
    """
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory  # type: ignore[import-untyped]

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(schema_b64))
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema_name))


def _decoder(channel: dict[str, Any]) -> Any:
    encoding = channel["encoding"]
    if encoding == "json":
        schema = json.loads(channel["schema"]) if channel.get("schema") else {}
        required = schema.get("required", [])

        def decode_json(data: bytes) -> Any:
            message = json.loads(data)
            missing = [k for k in required if k not in message]
            if missing:
                raise ValueError(f"{channel['topic']}: a message without {missing}")
            return message

        return decode_json
    if encoding == "protobuf":
        cls = protobuf_class(channel["schemaName"], channel["schema"])
        return cls.FromString
    raise ValueError(f"{channel['topic']}: an encoding this client does not read: {encoding}")


async def _connect(url: str, wait_s: float, **options: Any) -> Any:
    from websockets.asyncio.client import connect

    deadline = time.monotonic() + wait_s
    while True:
        try:
            return await connect(url, subprotocols=SUBPROTOCOLS, **options)  # type: ignore[arg-type]
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.05)


async def watch(
    url: str,
    topics: list[str],
    seconds: float,
    *,
    wait_s: float = 20.0,
    stall_s: float = 0.0,
) -> Session:
    """Watch a server as Foxglove does: subscribe once advertised, decode every message.

    Parameters
    ----------
    url : str
        The server (``ws://127.0.0.1:8765``).
    topics : list of str
        The topics to subscribe to.
    seconds : float
        How long to watch (less if the server closes).
    wait_s : float
        How long to retry connecting.
    stall_s : float
        Stop reading for that long right after subscribing (a viewer that hangs): the socket's
        buffers fill and the server must drop, not wait.

    Returns
    -------
    Session
        The server's info, its channels and the decoded messages.
    """
    from websockets.exceptions import ConnectionClosed

    session = Session()
    # A small receive queue: a stalled client stops reading the socket at once.
    ws = await _connect(url, wait_s, max_size=None, max_queue=1 if stall_s else 1024)
    session.subprotocol = str(ws.subprotocol)
    decoders: dict[int, Any] = {}
    subscribed: dict[int, int] = {}
    deadline = time.monotonic() + seconds
    try:
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(0.01, deadline - time.monotonic()))
            except TimeoutError:
                break
            decoded_ns = time.monotonic_ns()
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] == "serverInfo":
                    session.server_info = op
                elif op["op"] == "advertise":
                    wanted = []
                    for c in op["channels"]:
                        session.channels[c["id"]] = c
                        if c["topic"] in topics and c["id"] not in subscribed.values():
                            sub_id = len(subscribed) + 1
                            subscribed[sub_id] = c["id"]
                            decoders[sub_id] = _decoder(c)
                            wanted.append({"id": sub_id, "channelId": c["id"]})
                    if wanted:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": wanted}))
                        if stall_s:
                            await asyncio.sleep(stall_s)
                continue
            if not frame or frame[0] != MESSAGE_DATA:
                continue
            sub_id, log_time_ns = struct.unpack_from("<IQ", frame, 1)
            channel = session.channels[subscribed[sub_id]]
            message = decoders[sub_id](bytes(frame[13:]))
            session.messages.append(Received(channel["topic"], log_time_ns, decoded_ns, message))
    except ConnectionClosed:
        pass
    finally:
        await ws.close()
    return session


def watch_blocking(url: str, topics: list[str], seconds: float, **options: Any) -> Session:
    """:func:`watch` on an event loop of its own (for a thread or a plain caller).

    Parameters
    ----------
    url : str
        The server.
    topics : list of str
        The topics to subscribe to.
    seconds : float
        How long to watch.
    **options : Any
        :func:`watch`'s ``wait_s`` and ``stall_s``.

    Returns
    -------
    Session
        What :func:`watch` saw.
    """
    return asyncio.run(watch(url, topics, seconds, **options))
