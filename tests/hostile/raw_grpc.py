"""A raw HTTP/2 gRPC client (the `h2` package) for attacks a real gRPC client
never makes: calls whose responses it never lets in (its flow-control
windows stay at zero), many idle streams per connection, connections that
send the HTTP/2 preface and nothing else.

It reads what the server sends (so it sees refusals and GOAWAY) but never
sends a WINDOW_UPDATE, so no response DATA reaches it.
"""
import selectors
import socket
import struct
import time

import h2.config
import h2.connection
import h2.events
import h2.settings


def grpc_frame(payload: bytes) -> bytes:
    """A length-prefixed gRPC message."""
    return b"\x00" + struct.pack(">I", len(payload)) + payload


class RawConnection:
    """One HTTP/2 connection to HOST:PORT.

    `window` is the SETTINGS_INITIAL_WINDOW_SIZE it announces (0: the server
    may send no response DATA at all).
    """

    def __init__(self, target, window=0, token=None):
        host, port = target.rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)), timeout=10)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.authority = target
        self.token = token
        self.conn = h2.connection.H2Connection(
            h2.config.H2Configuration(client_side=True, header_encoding="utf-8"))
        self.conn.local_settings = h2.settings.Settings(
            client=True, initial_values={h2.settings.SettingCodes.INITIAL_WINDOW_SIZE: window,
                                         h2.settings.SettingCodes.ENABLE_PUSH: 0})
        self.conn.initiate_connection()
        self.status = {}         # stream id -> (grpc-status, grpc-message) once ended
        self.reset = set()       # stream ids reset by the server
        self.remote_max_streams = None
        self.closed = False      # GOAWAY received or the socket closed
        self.flush()

    def flush(self):
        data = self.conn.data_to_send()
        if data:
            self.sock.sendall(data)

    def start_call(self, method, request=b"", end_stream=True):
        """Opens a stream calling `method` ("/pkg.Service/Method"); its id."""
        stream = self.conn.get_next_available_stream_id()
        headers = [(":method", "POST"), (":scheme", "http"), (":path", method),
                   (":authority", self.authority), ("content-type", "application/grpc"),
                   ("te", "trailers")]
        if self.token:
            headers.append(("authorization", f"Bearer {self.token}"))
        self.conn.send_headers(stream, headers)
        if request or end_stream:
            data = grpc_frame(request)
            step = self.conn.max_outbound_frame_size
            for i in range(0, len(data), step):
                chunk = data[i:i + step]
                # The server's receive window: wait for it to open (this
                # client reads and acknowledges everything but responses).
                deadline = time.monotonic() + 10
                while (self.conn.local_flow_control_window(stream) < len(chunk)
                       and not self.closed and time.monotonic() < deadline):
                    self.flush()
                    self.pump(0.05)
                self.conn.send_data(stream, chunk, end_stream=end_stream and i + step >= len(data))
        self.flush()
        return stream

    def pump(self, seconds=0.2):
        """Reads and handles whatever arrives within `seconds`."""
        deadline = time.monotonic() + seconds
        while not self.closed:
            left = deadline - time.monotonic()
            if left <= 0:
                return
            self.sock.settimeout(left)
            try:
                data = self.sock.recv(1 << 20)
            except socket.timeout:
                return
            except OSError:
                self.closed = True
                return
            if not data:
                self.closed = True
                return
            self._handle(self.conn.receive_data(data))
            self.flush()

    def read_ready(self):
        """Handles what one recv returns (the socket is readable)."""
        try:
            data = self.sock.recv(1 << 20)
        except OSError:
            data = b""
        if not data:
            self.closed = True
            return
        self._handle(self.conn.receive_data(data))
        self.flush()

    def _handle(self, events):
        for event in events:
            if isinstance(event, (h2.events.ResponseReceived, h2.events.TrailersReceived)):
                fields = dict(event.headers)
                if "grpc-status" in fields:
                    self.status[event.stream_id] = (int(fields["grpc-status"]),
                                                    fields.get("grpc-message", ""))
            elif isinstance(event, h2.events.StreamReset):
                self.reset.add(event.stream_id)
            elif isinstance(event, h2.events.RemoteSettingsChanged):
                changed = event.changed_settings.get(h2.settings.SettingCodes.MAX_CONCURRENT_STREAMS)
                if changed is not None:
                    self.remote_max_streams = changed.new_value
            elif isinstance(event, h2.events.ConnectionTerminated):
                self.closed = True

    def refused(self, code=8):
        """Streams ended with grpc-status `code` (8: RESOURCE_EXHAUSTED)."""
        return {s: m for s, (c, m) in self.status.items() if c == code}

    def close(self):
        try:
            self.sock.close()
        except OSError:
            pass


def pump_all(connections, seconds=0.05):
    """Reads whatever arrives on any of `connections` within `seconds`."""
    selector = selectors.DefaultSelector()
    for c in connections:
        if not c.closed:
            selector.register(c.sock, selectors.EVENT_READ, c)
    deadline = time.monotonic() + seconds
    try:
        while selector.get_map():
            left = deadline - time.monotonic()
            if left <= 0:
                return
            for key, _ in selector.select(left):
                key.data.read_ready()
                if key.data.closed:
                    selector.unregister(key.fileobj)
    finally:
        selector.close()


def preface_only(target):
    """A connection that sends the HTTP/2 preface and SETTINGS, then idles."""
    host, port = target.rsplit(":", 1)
    sock = socket.create_connection((host, int(port)), timeout=10)
    sock.sendall(b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00")
    return sock
