"""Paths out: one JSON line per plan or hold (``Plan.to_json``), over UDP (a datagram to
``host:port``, from a socket bound to the interface that reaches it: 127.0.0.1 for a local
receiver) or TCP (the runtime listens on ``host:port``; every connected client gets every line;
a client that cannot keep up or goes away is dropped, never waited for).
"""

from __future__ import annotations

import json
import logging
import socket
import threading
import time
from typing import Any

from acousticdiffusion.runtime.config import PublishConfig, bind_error

log = logging.getLogger(__name__)


class PathPublisher:
    def __init__(self, cfg: PublishConfig) -> None:
        if cfg.transport not in ("udp", "tcp"):
            raise ValueError(f"PathPublisher handles udp and tcp, not {cfg.transport!r} (ROS 2 has its own bridge)")
        self.cfg = cfg
        self.sent = 0
        self._clients: list[socket.socket] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        if cfg.transport == "udp":
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                # Connecting binds the socket to the interface that reaches host (never 0.0.0.0).
                self._sock.connect((cfg.host, cfg.port))
            except OSError as exc:
                self._sock.close()
                raise bind_error("publish", cfg.host, cfg.port, exc) from None
            self.port = cfg.port
            self._thread = None
        else:
            self._sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                self._sock.bind((cfg.host, cfg.port))
            except OSError as exc:
                self._sock.close()
                raise bind_error("publish", cfg.host, cfg.port, exc) from None
            self._sock.listen(8)
            self._sock.settimeout(0.1)
            self.port = self._sock.getsockname()[1]
            self._thread = threading.Thread(target=self._accept, name="publisher", daemon=True)
            self._thread.start()
        log.info("paths: JSON lines over %s to %s:%d", cfg.transport.upper(), cfg.host, self.port)

    @property
    def local_address(self) -> tuple[str, int]:
        """The address the socket is bound to (UDP: the source of every datagram)."""
        host, port = self._sock.getsockname()[:2]
        return host, port

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                conn, peer = self._sock.accept()
            except socket.timeout:
                continue
            except OSError as exc:
                if self._stop.is_set():
                    return
                log.warning("paths: cannot accept a client (%s); still listening", exc)  # e.g. out of descriptors
                time.sleep(0.05)
                continue
            conn.setblocking(False)
            with self._lock:
                self._clients.append(conn)
            log.info("paths: client %s:%d connected", *peer[:2])

    def publish(self, msg: dict[str, Any]) -> None:
        data = (json.dumps(msg) + "\n").encode()
        if self.cfg.transport == "udp":
            # A datagram sent while nobody listened comes back as ICMP port unreachable, which a connected
            # UDP socket reports on its *next* send, dropping that datagram: send once more, so that the
            # first plan after the receiver comes up is not lost to a hold sent before it.
            for attempt in range(2):
                try:
                    self._sock.send(data)
                    break
                except ConnectionRefusedError as exc:
                    if attempt:
                        log.debug("paths: UDP send failed: %s", exc)
                except OSError as exc:  # nobody listening is normal for UDP; say so once in a while
                    log.debug("paths: UDP send failed: %s", exc)
                    break
        else:
            with self._lock:
                for c in list(self._clients):
                    try:
                        c.sendall(data)
                    except OSError as exc:
                        log.info("paths: dropping client (%s)", exc)
                        self._clients.remove(c)
                        c.close()
        self.sent += 1

    def close(self) -> None:
        self._stop.set()
        self._sock.close()
        with self._lock:
            for c in self._clients:
                c.close()
            self._clients.clear()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
