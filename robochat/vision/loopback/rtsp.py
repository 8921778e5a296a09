"""A minimal RTSP server on loopback serving an H.264 clip, that can go down and come back.

OPTIONS, DESCRIBE, SETUP (TCP interleaved, or UDP to the client's port), PLAY, TEARDOWN and
GET_PARAMETER: what FFmpeg's RTSP client (inside OpenCV) needs. 127.0.0.1 only.
"""

from __future__ import annotations

import contextlib
import re
import socket
import struct
import threading
from collections.abc import Callable, Iterator

from robochat.vision.loopback.h264 import LOOPBACK, H264Clip, Pacer, free_port, sdp

__all__ = ["RtspServer"]


class RtspServer:
    """A minimal RTSP server on ``127.0.0.1:port`` (ephemeral by default) serving one clip at
    ``rtsp://127.0.0.1:PORT/cam``. ``start()``/``stop()`` bring it up and down on the same
    port (an outage: connections close, new ones are refused). Each PLAY gets ``frames``
    frames (then the connection closes), or frames until stopped. A context manager."""

    def __init__(self, clip: H264Clip, port: int | None = None, path: str = "cam", frames: int | None = None) -> None:
        self.clip, self.path, self.frames = clip, path, frames
        self.port = port if port is not None else free_port(socket.SOCK_STREAM)
        self.url = f"rtsp://{LOOPBACK}:{self.port}/{path}"
        self.sessions = 0  # PLAYs served
        self._listener: socket.socket | None = None
        self._accept: threading.Thread | None = None
        self._conns: list[socket.socket] = []
        self._pacers: list[Pacer] = []
        self._lock = threading.Lock()

    def start(self) -> RtspServer:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((LOOPBACK, self.port))
        s.listen(4)
        s.settimeout(0.1)
        self._listener = s
        self._accept = threading.Thread(target=self._serve, args=(s,), daemon=True, name="rtsp-accept")
        self._accept.start()
        return self

    def stop(self) -> None:
        """Close the listener and every connection (the camera is gone)."""
        listener, self._listener = self._listener, None
        if listener is not None:
            listener.close()
        if self._accept is not None:
            self._accept.join(5)
            self._accept = None
        with self._lock:
            pacers, self._pacers = self._pacers, []
            conns, self._conns = self._conns, []
        for p in pacers:
            p.stop()
        for c in conns:
            with contextlib.suppress(OSError):
                c.shutdown(socket.SHUT_RDWR)
            c.close()

    def __enter__(self) -> RtspServer:
        return self.start() if self._listener is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _serve(self, listener: socket.socket) -> None:
        while self._listener is listener:
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.settimeout(None)
            with self._lock:
                self._conns.append(conn)
            threading.Thread(target=self._session, args=(conn,), daemon=True, name="rtsp-session").start()

    def _session(self, conn: socket.socket) -> None:
        send_lock = threading.Lock()
        udp: tuple[socket.socket, int] | None = None
        pacer: Pacer | None = None
        try:
            for method, headers in _requests(conn):
                cseq = headers.get("cseq", "0")
                extra = ""
                body = ""
                if method == "OPTIONS":
                    extra = "Public: OPTIONS, DESCRIBE, SETUP, PLAY, TEARDOWN, GET_PARAMETER\r\n"
                elif method == "DESCRIBE":
                    body = sdp(0, self.clip, control="trackID=0")
                    extra = f"Content-Base: {self.url}/\r\nContent-Type: application/sdp\r\n"
                elif method == "SETUP":
                    transport = headers.get("transport", "")
                    if "interleaved" in transport or "TCP" in transport:
                        extra = "Transport: RTP/AVP/TCP;unicast;interleaved=0-1\r\n"
                    else:
                        m = re.search(r"client_port=(\d+)", transport)
                        if m is None:
                            _reply(conn, send_lock, "461 Unsupported Transport", cseq)
                            continue
                        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                        udp = (sock, int(m.group(1)))
                        extra = f"Transport: RTP/AVP;unicast;client_port={m.group(1)}-{int(m.group(1)) + 1}\r\n"
                    extra += "Session: 12345678;timeout=60\r\n"
                elif method == "PLAY":
                    pacer = Pacer(self.clip, self._sender(conn, send_lock, udp))
                    with self._lock:
                        self._pacers.append(pacer)
                    extra = "Session: 12345678\r\nRange: npt=0.000-\r\n"
                    _reply(conn, send_lock, "200 OK", cseq, extra)
                    self.sessions += 1
                    pacer.start(self.frames)
                    if self.frames is not None:
                        pacer.wait(self.frames / self.clip.fps + 10)
                        break
                    continue
                elif method == "TEARDOWN":
                    _reply(conn, send_lock, "200 OK", cseq)
                    break
                elif method != "GET_PARAMETER":
                    _reply(conn, send_lock, "501 Not Implemented", cseq)
                    continue
                _reply(conn, send_lock, "200 OK", cseq, extra, body)
        except OSError:
            pass
        finally:
            if pacer is not None:
                pacer.stop()
            if udp is not None:
                udp[0].close()
            with contextlib.suppress(OSError):
                conn.close()

    @staticmethod
    def _sender(
        conn: socket.socket, lock: threading.Lock, udp: tuple[socket.socket, int] | None
    ) -> Callable[[list[bytes]], None]:
        if udp is not None:
            sock, port = udp

            def send_udp(packets: list[bytes]) -> None:
                for p in packets:
                    with contextlib.suppress(ConnectionRefusedError):
                        sock.sendto(p, (LOOPBACK, port))

            return send_udp

        def send_tcp(packets: list[bytes]) -> None:
            data = b"".join(b"$\x00" + struct.pack("!H", len(p)) + p for p in packets)
            with lock:
                conn.sendall(data)

        return send_tcp


def _reply(conn: socket.socket, lock: threading.Lock, status: str, cseq: str, extra: str = "", body: str = "") -> None:
    head = f"RTSP/1.0 {status}\r\nCSeq: {cseq}\r\n{extra}"
    if body:
        head += f"Content-Length: {len(body.encode())}\r\n"
    with lock:
        conn.sendall((head + "\r\n" + body).encode())


def _requests(conn: socket.socket) -> Iterator[tuple[str, dict[str, str]]]:
    """RTSP requests read from a connection (interleaved RTCP from the client skipped)."""
    buf = b""
    while True:
        while buf.startswith(b"$"):
            if len(buf) < 4:
                break
            size = struct.unpack("!H", buf[2:4])[0]
            if len(buf) < 4 + size:
                break
            buf = buf[4 + size :]
        end = buf.find(b"\r\n\r\n")
        if end >= 0 and not buf.startswith(b"$"):
            head, buf = buf[:end].decode("latin-1"), buf[end + 4 :]
            lines = head.split("\r\n")
            headers = {}
            for line in lines[1:]:
                k, _, v = line.partition(":")
                headers[k.strip().lower()] = v.strip()
            length = int(headers.get("content-length", "0") or 0)
            while len(buf) < length:
                chunk = conn.recv(65536)
                if not chunk:
                    return
                buf += chunk
            buf = buf[length:]
            yield lines[0].split(" ", 1)[0].upper(), headers
            continue
        chunk = conn.recv(65536)
        if not chunk:
            return
        buf += chunk
