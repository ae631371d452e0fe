"""Shared by the Python client's tests: the integration harness (tests/integration/harness.py:
the real server on a free loopback port) and the package from clients/python on sys.path, and
a TCP proxy on loopback that can cut every connection and refuse new ones for a while."""
import os
import socket
import sys
import threading

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
CLIENT_DIR = os.path.join(ROOT, "clients", "python")
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
sys.path.insert(0, CLIENT_DIR)

from harness import Server, main, wait_for  # noqa: E402,F401
import shiptwin  # noqa: E402,F401


class DropProxy:
    """Forwards 127.0.0.1:<port> to 127.0.0.1:<target_port>. drop_all() cuts every connection
    (both sides, at once, as a network failure would); while `refusing`, new connections are
    accepted and closed at once. Use as a context manager."""

    def __init__(self, target_port: int):
        self.target_port = target_port
        self.refusing = False
        self.accepted = 0
        self._lock = threading.Lock()
        self._socks = []
        self._lsock = socket.create_server(("127.0.0.1", 0))
        self._lsock.settimeout(0.2)
        self.port = self._lsock.getsockname()[1]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._accept, daemon=True)
        self._thread.start()

    @property
    def base(self):
        return f"http://127.0.0.1:{self.port}"

    def _accept(self):
        while not self._stop.is_set():
            try:
                c, _ = self._lsock.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            if self.refusing:
                c.close()
                continue
            try:
                u = socket.create_connection(("127.0.0.1", self.target_port), timeout=5)
            except OSError:
                c.close()
                continue
            self.accepted += 1
            with self._lock:
                self._socks += [c, u]
            for a, b in ((c, u), (u, c)):
                threading.Thread(target=self._pump, args=(a, b), daemon=True).start()

    @staticmethod
    def _pump(src, dst):
        try:
            while True:
                data = src.recv(65536)
                if not data:
                    break
                dst.sendall(data)
        except OSError:
            pass
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def drop_all(self):
        with self._lock:
            socks, self._socks = self._socks, []
        for s in socks:
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
            s.close()
        return len(socks) // 2

    def close(self):
        self._stop.set()
        self._lsock.close()
        self.drop_all()
        self._thread.join(2)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
