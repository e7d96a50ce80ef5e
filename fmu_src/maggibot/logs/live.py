"""A run served live over the Foxglove WebSocket protocol, next to the MCAP file it writes.

:class:`LiveServer` starts the official Foxglove SDK's server (``foxglove-sdk`` on PyPI, the
optional extra ``maggibot[live]``) on 127.0.0.1 and opens one channel per log topic with the
same protobuf schema (a ``FileDescriptorSet``) as the MCAP file.  :class:`~maggibot.logs.writer.
RobotLog` hands every message it writes to :meth:`LiveServer.write` too, with the same log time,
so a viewer connected live sees exactly what the file holds.  The server lives where the log is
written (the writer process, see :mod:`maggibot.logs.sink`): the simulating process pays nothing
for it, and a channel without a subscribed client is skipped (the writer pays 0.1 us a message).

The SDK speaks the ``foxglove.sdk.v1`` subprotocol: current Foxglove apps connect ("Open
connection" -> Foxglove WebSocket, ``ws://localhost:8765``), Lichtblick 1.x connects too; clients
of the old ``@foxglove/ws-protocol`` 0.x (``foxglove.websocket.v1`` only) are refused.
"""

from __future__ import annotations

from typing import Any

from ..core.errors import MaggibotError

DEFAULT_PORT = 8765
HOST = "127.0.0.1"
SUBPROTOCOL = "foxglove.sdk.v1"


class LiveError(MaggibotError):
    """The live server cannot start (SDK missing, port in use)."""


class LiveServer:
    """A Foxglove WebSocket server with one channel per topic of ``topics`` (topic -> message class)."""

    def __init__(self, topics: dict[str, Any], port: int = DEFAULT_PORT, host: str = HOST) -> None:
        try:
            import foxglove
        except ImportError:
            raise LiveError("--live needs the Foxglove SDK: pip install 'maggibot[live]'") from None
        self._ctx = foxglove.Context()
        #: Set when a client subscribes (from the SDK's thread): the writer then re-sends what a
        #: newcomer would otherwise wait for (the whole path, the robot's drawing).
        self.joined = False
        try:
            self._server = foxglove.start_server(
                name="maggibot", host=host, port=port, context=self._ctx, server_listener=_joins(self)
            )
        except RuntimeError as exc:
            if "in use" in str(exc):
                raise LiveError(
                    f"--live: port {port} on {host} is in use (choose another with --port)"
                ) from None
            raise LiveError(f"--live: cannot start the server on {host}:{port}: {exc}") from None
        from mcap_protobuf.schema import build_file_descriptor_set

        self.port: int = self._server.port
        self._channels: dict[str, Any] = {}
        schemas: dict[str, Any] = {}
        for topic, cls in topics.items():
            name = cls.DESCRIPTOR.full_name
            if name not in schemas:
                fds = build_file_descriptor_set(cls).SerializeToString()
                schemas[name] = foxglove.Schema(name=name, encoding="protobuf", data=fds)
            self._channels[topic] = foxglove.Channel(
                topic, schema=schemas[name], message_encoding="protobuf", context=self._ctx
            )

    def write(self, topic: str, data: bytes, t_ns: int) -> None:
        """One serialized message on ``topic`` with log time ``t_ns`` (dropped without a subscriber)."""
        ch = self._channels[topic]
        if ch.has_sinks():  # a subscribed client (0.1 us; log() costs 1 us even without one)
            ch.log(data, log_time=t_ns)

    def take_joined(self) -> bool:
        """True once after a client subscribed to a channel."""
        if self.joined:
            self.joined = False
            return True
        return False

    def close(self) -> None:
        """Stop the server (connected clients see the connection close)."""
        for ch in self._channels.values():
            ch.close()
        self._server.stop()


def _joins(server: LiveServer) -> Any:
    """The SDK's server listener: marks ``server`` when a client subscribes (the SDK is imported)."""
    from foxglove.websocket import ChannelView, Client, ServerListener

    class Joins(ServerListener):
        def on_subscribe(self, client: Client, channel: ChannelView) -> None:
            server.joined = True

    return Joins()
