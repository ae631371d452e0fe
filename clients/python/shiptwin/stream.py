"""WebSocket streams as iterators (async: AsyncStream, sync: Stream) that reconnect after a
dropped connection and resume where they were.

Each telemetry frame's `seq` is remembered per twin. After a reconnect the stream sends
`{"op": "resume", "since_seq": N}` (with `"twin"` on the fleet stream, after re-subscribing): the
server replays the frames it still holds after N and sends a `gap` message for those it no
longer holds (docs/api.md, "WebSocket"). Frames that arrive twice (written before the resume was
read) are dropped by seq, so the iterator yields each seq at most once, in order.

Messages are dicts as the server sends them (`hello`, `telemetry`, `event`, `gap`, `error`,
`pong`, `measure_ack`); with binary=True the telemetry frames come as `shiptwin.bin.v1` binary
messages and are decoded to dicts of the same shape (the frame's 20 values: see binary.FIELDS).
"""
import asyncio
import json
import threading
import urllib.parse
from typing import Any, Dict, Iterable, List, Optional

import websockets
import websockets.exceptions

from .binary import JSON_SUBPROTOCOL, SUBPROTOCOL, decode_frame
from .errors import ApiError

# Close codes after which the stream ends instead of reconnecting: 1000 (the twin was deleted,
# or a normal close), 1008 is "not keeping up" (reconnect: the server says so) and is retried.
_FINAL_CLOSE_CODES = {1000}


class AsyncStream:
    """`async for msg in AsyncStream(...)`; see Twin.astream() and Client.afleet_stream()."""

    def __init__(self, client, path: str, *, twins: Optional[Iterable[str]] = None,
                 hz: Optional[float] = None, binary: bool = False,
                 since_seq: Optional[int] = None, types: Optional[Iterable[str]] = None,
                 reconnect: bool = True, max_reconnects: int = 10,
                 backoff_s: float = 0.2, max_backoff_s: float = 5.0,
                 open_timeout: float = 10.0, write: bool = False):
        self._client = client
        self._path = path
        self._fleet = twins is not None
        self._twins: List[str] = list(twins or [])
        self._hz = hz
        self._binary = binary
        self._types = set(types) if types is not None else None
        self._reconnect = reconnect
        self._max_reconnects = max_reconnects
        self._backoff_s = backoff_s
        self._max_backoff_s = max_backoff_s
        self._open_timeout = open_timeout
        self._write = write
        self._ws = None
        self._closed = False
        self.last_seq: Dict[Optional[str], int] = {}
        if since_seq is not None:
            if self._fleet:
                for t in self._twins:
                    self.last_seq[t] = since_seq
            else:
                self.last_seq[None] = since_seq
        self.connects = 0        # connections opened (1 + reconnects)
        self.resumes: List[Dict[str, Any]] = []  # every resume op sent, in order
        self.subprotocol: Optional[str] = None

    # -- connection ------------------------------------------------------------------------
    def _url(self) -> str:
        base = self._client.base_url.replace("http", "ws", 1)
        q = {}
        if self._hz is not None and not self._fleet:
            q["hz"] = repr(float(self._hz))
        url = base + self._path
        return url + ("?" + urllib.parse.urlencode(q) if q else "")

    async def _open(self):
        headers = self._client._auth_headers(write=self._write)
        subprotocols = [SUBPROTOCOL] if self._binary else [JSON_SUBPROTOCOL]
        try:
            ws = await websockets.connect(self._url(), extra_headers=headers,
                                          subprotocols=subprotocols, max_size=2 ** 24,
                                          open_timeout=self._open_timeout)
        except websockets.exceptions.InvalidStatusCode as e:
            hdrs = {k.lower(): v for k, v in (getattr(e, "headers", None) or {}).items()}
            raise ApiError.from_answer(e.status_code, "", hdrs, b"", "GET", self._url()) from None
        self.subprotocol = ws.subprotocol
        self.connects += 1
        if self._fleet:
            if self._twins:
                sub = {"op": "subscribe", "twins": list(self._twins)}
                if self._hz is not None:
                    sub["hz"] = self._hz
                await ws.send(json.dumps(sub))
            for twin, seq in self.last_seq.items():
                if twin in self._twins:
                    await self._send_resume(ws, {"op": "resume", "since_seq": seq, "twin": twin})
        elif None in self.last_seq:
            await self._send_resume(ws, {"op": "resume", "since_seq": self.last_seq[None]})
        return ws

    async def _send_resume(self, ws, op):
        self.resumes.append(op)
        await ws.send(json.dumps(op))

    async def _connect(self):
        delay = self._backoff_s
        attempt = 0
        while True:
            try:
                self._ws = await self._open()
                return
            except ApiError as e:
                # Limits and restarts are worth waiting for; anything else (404, 401, ...) is final.
                if e.status not in (429, 503) or not self._reconnect or attempt >= self._max_reconnects:
                    raise
                await asyncio.sleep(e.retry_after or delay)
            except (OSError, asyncio.TimeoutError, websockets.exceptions.WebSocketException):
                if not self._reconnect or attempt >= self._max_reconnects:
                    raise
                await asyncio.sleep(delay)
            attempt += 1
            delay = min(delay * 2, self._max_backoff_s)

    # -- iteration -------------------------------------------------------------------------
    def __aiter__(self):
        return self

    async def __anext__(self) -> Dict[str, Any]:
        while True:
            if self._closed:
                raise StopAsyncIteration
            if self._ws is None:
                await self._connect()
            try:
                raw = await self._ws.recv()
            except websockets.exceptions.ConnectionClosed as e:
                code = e.rcvd.code if e.rcvd is not None else None
                self._ws = None
                if self._closed or code in _FINAL_CLOSE_CODES:
                    self._closed = True  # ended: a later next() must not reconnect
                    raise StopAsyncIteration from None
                if not self._reconnect:
                    raise
                continue
            msg = decode_frame(raw) if isinstance(raw, (bytes, bytearray)) else json.loads(raw)
            if msg.get("type") == "telemetry":
                key = msg.get("twin") if self._fleet else None
                seq = msg.get("seq")
                last = self.last_seq.get(key)
                if last is not None and seq <= last:
                    continue  # already yielded (replayed after a resume)
                self.last_seq[key] = seq
            if self._types is not None and msg.get("type") not in self._types:
                continue
            return msg

    # -- client messages -------------------------------------------------------------------
    async def send(self, message: Dict[str, Any]):
        """Sends one client message (an `op`), connecting first when needed."""
        if self._ws is None:
            await self._connect()
        await self._ws.send(json.dumps(message))

    async def set_rate(self, hz: float, twins: Optional[List[str]] = None):
        """`set_rate`; remembered for reconnects."""
        msg = {"op": "set_rate", "hz": hz}
        if twins is not None:
            msg["twins"] = list(twins)
        else:
            self._hz = hz  # the query (twin stream) or the subscribe (fleet) of a reconnect
        await self.send(msg)

    async def ping(self):
        await self.send({"op": "ping"})

    async def subscribe(self, twins: Iterable[str], hz: Optional[float] = None):
        """Fleet stream: follow more twins (kept across reconnects)."""
        twins = [t for t in twins if t not in self._twins]
        self._twins.extend(twins)
        msg = {"op": "subscribe", "twins": twins}
        if hz is not None:
            msg["hz"] = hz
        await self.send(msg)

    async def unsubscribe(self, twins: Iterable[str]):
        twins = list(twins)
        self._twins = [t for t in self._twins if t not in twins]
        await self.send({"op": "unsubscribe", "twins": twins})

    async def measure(self, items: List[Dict[str, Any]]):
        """A measured twin's `measure` op; its answer arrives as a `measure_ack` message."""
        await self.send({"op": "measure", "items": list(items)})

    async def drop_connection(self):
        """Closes the socket without ending the stream: the next read reconnects and resumes
        (what a network failure does; for tests and for moving to another replica)."""
        if self._ws is not None:
            ws, self._ws = self._ws, None
            ws.transport.abort() if ws.transport is not None else None

    async def close(self):
        self._closed = True
        if self._ws is not None:
            ws, self._ws = self._ws, None
            try:
                await ws.close()
            except websockets.exceptions.ConnectionClosed:
                pass  # already closed by the server (deleted twin, shutdown) or the network

    async def __aenter__(self):
        return self

    async def __aexit__(self, *exc):
        await self.close()


class Stream:
    """The synchronous form: `for msg in twin.stream(): ...`. It runs the async stream on an event
    loop of its own in a background thread, so it also works where an event loop is already
    running in the caller's thread (a Jupyter notebook). Its methods mirror AsyncStream's;
    `timeout` on next_message bounds one wait."""

    def __init__(self, client, path: str, **kw):
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True,
                                        name="shiptwin-stream")
        self._thread.start()
        self._a = AsyncStream(client, path, **kw)

    @property
    def last_seq(self):
        return self._a.last_seq

    @property
    def connects(self):
        return self._a.connects

    @property
    def resumes(self):
        return self._a.resumes

    @property
    def subprotocol(self):
        return self._a.subprotocol

    def _run(self, coro, timeout=None):
        if self._loop.is_closed():
            coro.close()
            raise RuntimeError("the stream is closed")
        if timeout is not None:
            coro = asyncio.wait_for(coro, timeout)
        return asyncio.run_coroutine_threadsafe(coro, self._loop).result()

    def __iter__(self):
        return self

    def __next__(self):
        try:
            return self._run(self._a.__anext__())
        except StopAsyncIteration:
            raise StopIteration from None

    def next_message(self, timeout: Optional[float] = None):
        """The next message, waiting at most `timeout` s (TimeoutError after; StopIteration
        when the stream has ended)."""
        try:
            return self._run(self._a.__anext__(), timeout)
        except StopAsyncIteration:
            raise StopIteration from None
        except asyncio.TimeoutError:
            raise TimeoutError(f"no stream message in {timeout} s") from None

    def send(self, message):
        self._run(self._a.send(message))

    def set_rate(self, hz, twins=None):
        self._run(self._a.set_rate(hz, twins))

    def ping(self):
        self._run(self._a.ping())

    def subscribe(self, twins, hz=None):
        self._run(self._a.subscribe(twins, hz))

    def unsubscribe(self, twins):
        self._run(self._a.unsubscribe(twins))

    def measure(self, items):
        self._run(self._a.measure(items))

    def drop_connection(self):
        self._run(self._a.drop_connection())

    def close(self):
        if self._loop.is_closed():
            return
        try:
            self._run(self._a.close())
        finally:
            self._loop.call_soon_threadsafe(self._loop.stop)
            self._thread.join(10)
            self._loop.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
