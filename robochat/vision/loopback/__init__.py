"""Real H.264 camera streams on loopback, for tests and benchmarks: RTP over UDP and RTSP.

A BlueROV2 sends its camera as RTP/H.264 over UDP (BlueOS's default, port 5600) or serves it
over RTSP. To test :mod:`robochat.vision.streams` against the real thing without a vehicle,
this module encodes frames to H.264 with PyAV (its wheel bundles FFmpeg with libx264),
packetizes them into RTP itself (RFC 6184: single NAL units and FU-A fragments) and sends them
paced in real time, to 127.0.0.1 only:

* :class:`RtpSender` sends a clip over UDP to a port, as ``udpsink host=... port=5600`` does;
* :class:`RtspServer` serves a clip to RTSP clients (OPTIONS, DESCRIBE, SETUP with TCP
  interleaved or UDP transport, PLAY, TEARDOWN), and can be taken down and brought back on the
  same port to play an outage.

Needs PyAV (``pip install av``; in the ``test`` extra). Nothing here touches a real network:
every address is 127.0.0.1. Modules: :mod:`.h264` (clips, RTP, the UDP sender), :mod:`.rtsp`.

May import: the standard library, numpy and PyAV; nothing else of robochat.
"""

from robochat.vision.loopback.h264 import H264Clip, RtpSender, encode_clip, free_port, rtp_packets, sdp, test_pattern
from robochat.vision.loopback.rtsp import RtspServer

__all__ = ["H264Clip", "RtpSender", "RtspServer", "encode_clip", "free_port", "rtp_packets", "sdp", "test_pattern"]
