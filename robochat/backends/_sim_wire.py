"""The vehicle simulator's wire: its loopback sockets (a TCP listener, as SITL's port 5760, with
the clients it accepted, and a UDP socket that answers whoever wrote to it) and one MAVLink
parser per peer. It moves bytes only; what they mean is the vehicle's (``mavlink_sim``), and so
are the link faults (a cut tether, a muted or frozen vehicle), which decide whether it is used."""

from __future__ import annotations

import select
import socket
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

__all__ = ["SimWire"]


class SimWire:
    """The sockets on ``host`` (port 0: ephemeral; None: not opened). ``open()`` binds them,
    ``poll()`` accepts and reads, ``send()`` writes to every client and UDP peer."""

    def __init__(self, host: str, tcp_port: int | None, udp_port: int | None) -> None:
        self.host, self._tcp_port, self._udp_port = host, tcp_port, udp_port
        self._tcp: socket.socket | None = None
        self._udp: socket.socket | None = None
        self._clients: list[tuple[socket.socket, Any]] = []
        self._peers: dict[tuple[str, int], Any] = {}

    def open(self) -> None:
        if self._tcp_port is not None:
            self._tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._tcp.bind((self.host, self._tcp_port))
            self._tcp.listen(4)
        if self._udp_port is not None:
            self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._udp.bind((self.host, self._udp_port))

    def close(self) -> None:
        for client, _ in self._clients:
            client.close()
        for sock in (self._tcp, self._udp):
            if sock is not None:
                sock.close()

    @property
    def tcp_url(self) -> str:
        assert self._tcp is not None
        return f"tcp:{self.host}:{self._tcp.getsockname()[1]}"

    @property
    def udp_url(self) -> str:
        assert self._udp is not None
        return f"udpout:{self.host}:{self._udp.getsockname()[1]}"

    def poll(self, timeout: float, feed: Callable[[Any, bytes], None]) -> None:
        """Wait up to ``timeout`` s for a connection or bytes; hand bytes to ``feed(parser, data)``
        with the sender's own parser (a MAVLink stream is parsed per peer)."""
        socks = [c for c, _ in self._clients] + [s for s in (self._tcp, self._udp) if s is not None]
        try:
            ready, _, _ = select.select(socks, [], [], timeout)
        except (OSError, ValueError):
            return
        for sock in ready:
            try:
                if sock is self._tcp:
                    conn, _ = sock.accept()
                    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                    self._clients.append((conn, mav.MAVLink(None)))
                elif sock is self._udp:
                    data, addr = sock.recvfrom(65536)
                    parser = self._peers.setdefault(addr, mav.MAVLink(None))
                    feed(parser, data)
                else:
                    data = sock.recv(65536)
                    parser = next(p for c, p in self._clients if c is sock)
                    if not data:
                        self._drop(sock)
                    else:
                        feed(parser, data)
            except OSError:
                if sock not in (self._tcp, self._udp):
                    self._drop(sock)

    def send_tcp(self, buf: bytes) -> None:
        """To every TCP client (a client that cannot take it is dropped)."""
        for sock, _ in list(self._clients):
            try:
                sock.sendall(buf)
            except OSError:
                self._drop(sock)

    def send(self, buf: bytes) -> None:
        """To every TCP client and every UDP peer heard from."""
        self.send_tcp(buf)
        if self._udp is not None:
            for addr in list(self._peers):
                try:
                    self._udp.sendto(buf, addr)
                except OSError:
                    pass

    def _drop(self, sock: socket.socket) -> None:
        self._clients = [(c, p) for c, p in self._clients if c is not sock]
        sock.close()
