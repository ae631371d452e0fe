"""Raw-socket HTTP and WebSocket helpers for the transport probes (RFC 9112 requests written by
hand, RFC 6455 frames built byte by byte, so that the probes can send what no client library
would). Every read has a timeout."""
import base64
import os
import socket
import struct
import time


def connect(port, rcvbuf=None, timeout=5.0):
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.settimeout(timeout)
    s.connect(("127.0.0.1", port))
    return s


def read_http_response(sock, timeout=5.0, leftover=b""):
    """-> (status, headers dict lower-case, body bytes, rest bytes) or None when the peer closed
    before a status line. `leftover`: bytes already read after a previous answer."""
    sock.settimeout(timeout)
    data = leftover
    deadline = time.monotonic() + timeout
    while b"\r\n\r\n" not in data:
        if time.monotonic() > deadline:
            raise TimeoutError("no response head")
        try:
            chunk = sock.recv(65536)
        except ConnectionResetError:
            chunk = b""
        if not chunk:
            return None
        data += chunk
    head, rest = data.split(b"\r\n\r\n", 1)
    lines = head.decode("latin-1").split("\r\n")
    status = int(lines[0].split()[1])
    headers = {}
    for line in lines[1:]:
        k, _, v = line.partition(":")
        headers[k.strip().lower()] = v.strip()
    length = int(headers.get("content-length", "0"))
    while len(rest) < length and time.monotonic() < deadline:
        chunk = sock.recv(65536)
        if not chunk:
            break
        rest += chunk
    return status, headers, rest[:length], rest[length:]


def closed_by_peer(sock, timeout):
    """True when the peer closes (EOF or reset) within `timeout` seconds; data is discarded."""
    sock.settimeout(0.2)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            chunk = sock.recv(65536)
        except socket.timeout:
            continue
        except (ConnectionResetError, BrokenPipeError):
            return True
        if not chunk:
            return True
    return False


def upgrade(port, path, extra_headers="", rcvbuf=None):
    """Opens a WebSocket by hand. -> (socket, status, headers, leftover bytes)."""
    s = connect(port, rcvbuf=rcvbuf)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
               f"Sec-WebSocket-Version: 13\r\n{extra_headers}\r\n").encode())
    r = read_http_response(s)
    if r is None:
        return s, None, {}, b""
    status, headers, _, rest = r
    return s, status, headers, rest


def frame(opcode, payload=b"", fin=True, rsv=0, mask=True, length_override=None):
    """One RFC 6455 frame (client frames are masked unless mask=False)."""
    b0 = (0x80 if fin else 0) | (rsv << 4) | opcode
    n = len(payload) if length_override is None else length_override
    mbit = 0x80 if mask else 0
    if n < 126:
        head = struct.pack("!BB", b0, mbit | n)
    elif n < 65536:
        head = struct.pack("!BBH", b0, mbit | 126, n)
    else:
        head = struct.pack("!BBQ", b0, mbit | 127, n)
    if not mask:
        return head + payload
    key = os.urandom(4)
    masked = bytes(c ^ key[i % 4] for i, c in enumerate(payload))
    return head + key + masked


def close_payload(code, reason=b""):
    return struct.pack("!H", code) + reason


class FrameReader:
    """Reads server frames (unmasked) from a socket."""

    def __init__(self, sock, leftover=b""):
        self.sock = sock
        self.buf = leftover

    def _need(self, n, deadline):
        while len(self.buf) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("frame read timed out")
            self.sock.settimeout(min(left, 1.0))
            try:
                chunk = self.sock.recv(65536)
            except socket.timeout:
                continue
            except ConnectionResetError:
                chunk = b""
            if not chunk:
                raise EOFError("connection closed")
            self.buf += chunk

    def next(self, timeout=5.0):
        """-> (fin, opcode, payload)."""
        deadline = time.monotonic() + timeout
        self._need(2, deadline)
        b0, b1 = self.buf[0], self.buf[1]
        n = b1 & 0x7F
        pos = 2
        if n == 126:
            self._need(4, deadline)
            n = struct.unpack("!H", self.buf[2:4])[0]
            pos = 4
        elif n == 127:
            self._need(10, deadline)
            n = struct.unpack("!Q", self.buf[2:10])[0]
            pos = 10
        self._need(pos + n, deadline)
        payload = self.buf[pos:pos + n]
        self.buf = self.buf[pos + n:]
        return bool(b0 & 0x80), b0 & 0x0F, payload

    def close_code(self, timeout=5.0):
        """Skips data frames until a close frame; -> its code (None for an empty close, 'eof' when
        the connection ended without one)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                _, op, payload = self.next(max(0.05, deadline - time.monotonic()))
            except EOFError:
                return "eof"
            if op == 8:
                return struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else None
