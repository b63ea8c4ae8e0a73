"""H.264 of the chase camera: encoded once, logged as ``rr.VideoStream`` and remuxed to MP4.

The frames of a run are encoded with libx264 (through PyAV) into Annex B samples, exactly one
per frame and in frame order: no B-frames and no lookahead (``tune=zerolatency``), so the
presentation order is the decoding order and a sample's time is its frame's time, which is
what ``rr.VideoStream`` needs. Every ``gop_seconds`` there is an IDR frame (scene-cut
detection is off, so keyframes come exactly every ``gop`` frames and only there), and every
IDR sample carries the SPS and PPS in-band. That makes segments encoded independently (one
:func:`encode_segment` per worker process, each starting with an IDR frame) concatenable:
``sum(segments, [])`` is a valid stream (each segment starts a new GOP: segment lengths that
are multiples of ``gop`` keep the keyframes evenly spaced). One encoder thread makes the
output bit-for-bit deterministic: the same frames with the same settings give the same bytes,
in any process.

Colour: RGB is converted to limited-range BT.709 YCbCr 4:2:0 (``yuv420p``), and the stream
says so in its VUI (colour primaries, transfer, matrix and range), so decoders (PyAV, the
Rerun viewer) convert back with the same matrix.

The default x264 preset is ``veryfast`` at crf 23: docs/engine.md compares the presets'
cost, size and PSNR on the chase camera's frames.

Typical use (the main process concatenates the workers' segments in frame order)::

    samples = encode_segment(frames, 640, 480, fps=30)          # or sum(segments, [])
    log_video_stream(rec, CAMERA, times, samples)                # seekable in the viewer
    write_mp4("run.mp4", samples, fps=30, width=640, height=480) # no re-encoding
"""

from __future__ import annotations

import dataclasses
import math
import os
from fractions import Fraction
from pathlib import Path

import numpy as np

__all__ = ["H264Encoder", "encode_segment", "is_keyframe", "nal_unit_types", "write_mp4",
           "log_video_stream", "decode_samples", "PRESETS", "DEFAULT_PRESET", "DEFAULT_CRF",
           "Encoding"]

#: libx264 presets, fastest first.
PRESETS = ("ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow",
           "slower", "veryslow", "placebo")
DEFAULT_PRESET = "veryfast"
DEFAULT_CRF = 23.0


@dataclasses.dataclass(frozen=True)
class Encoding:
    """How a rendered video is encoded: libx264's constant rate factor ``crf`` (lower is
    better and larger) and ``preset`` (:data:`PRESETS`; faster gives larger samples), and
    ``segment_seconds``, the simulated seconds of each independently encoded segment, which
    is also the keyframe interval. :class:`H264Encoder` checks crf and preset."""

    crf: float = DEFAULT_CRF
    preset: str = DEFAULT_PRESET
    segment_seconds: float = 2.0

    def __post_init__(self):
        s = self.segment_seconds
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) \
                or s <= 0:
            raise ValueError(f"segment_seconds: expected simulated seconds > 0, got {s!r}")

# H.264 nal_unit_type values (ITU-T H.264 table 7-1)
_NAL_IDR = 5

# AVColorSpace / AVColorPrimaries / AVColorTransferCharacteristic BT709 = 1, AVCOL_RANGE_MPEG = 1
_BT709 = 1
_RANGE_LIMITED = 1


def _positive_number(name: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or \
            not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")
    return float(v)


def _frame_size(width, height) -> tuple[int, int]:
    for name, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 2:
            raise ValueError(f"{name}: expected an integer >= 2, got {v!r}")
        if v % 2:
            raise ValueError(f"{name} = {v}: H.264 4:2:0 (yuv420p) needs an even frame size")
    if width > 8192 or height > 8192:
        raise ValueError(f"frame size {width}x{height}: expected at most 8192 per side")
    return int(width), int(height)


def _rate(fps) -> Fraction:
    """``fps`` as an exact fraction (30.0 -> 30, 12.5 -> 25/2, 29.97 -> 2997/100)."""
    return Fraction(_positive_number("fps", fps)).limit_denominator(1001)


def nal_unit_types(sample: bytes) -> list[int]:
    """The ``nal_unit_type`` of each NAL unit of an Annex B sample, in order (start codes
    ``00 00 01`` or ``00 00 00 01``; emulation prevention keeps them out of the payloads)."""
    if not isinstance(sample, (bytes, bytearray, memoryview)):
        raise ValueError(f"sample: expected bytes, got {type(sample).__name__}")
    data = bytes(sample)
    out, i = [], data.find(b"\x00\x00\x01")
    while i >= 0 and i + 3 < len(data):
        out.append(data[i + 3] & 0x1F)
        i = data.find(b"\x00\x00\x01", i + 3)
    return out


def is_keyframe(sample: bytes) -> bool:
    """Whether an Annex B sample holds an IDR slice (a point a decoder can start from)."""
    return _NAL_IDR in nal_unit_types(sample)


class H264Encoder:
    """libx264 encoder of RGB frames into Annex B samples, one per frame, in order.

      width, height: frame size in pixels, both even (4:2:0 chroma).
      fps: frames per second (> 0); sets the rate control's time base.
      gop_seconds: keyframe (IDR) interval in seconds; ``gop = max(1, round(gop_seconds *
        fps))`` frames, the first frame and every gop-th after it being IDR frames.
      crf: constant rate factor, 0 (lossless) .. 51; lower is better and larger.
      preset: a libx264 preset (:data:`PRESETS`); faster presets give larger samples.

    :meth:`encode` takes one (height, width, 3) uint8 RGB frame and returns the samples that
    came out (with this configuration always exactly one); :meth:`flush` returns whatever is
    left and ends the encoder. ``frames`` counts the frames given so far.

    Raises ValueError for bad arguments or a frame of the wrong shape or dtype, RuntimeError
    for a frame after :meth:`flush`.
    """

    def __init__(self, width: int, height: int, fps: float, *, gop_seconds: float = 2.0,
                 crf: float = DEFAULT_CRF, preset: str = DEFAULT_PRESET):
        import av
        from av.video.reformatter import VideoReformatter

        self.width, self.height = _frame_size(width, height)
        self.rate = _rate(fps)
        self.fps = float(self.rate)
        gop_seconds = _positive_number("gop_seconds", gop_seconds)
        self.gop = max(1, round(gop_seconds * self.fps))
        if isinstance(crf, bool) or not isinstance(crf, (int, float, np.integer, np.floating)) \
                or not 0 <= crf <= 51:
            raise ValueError(f"crf: expected a number in 0..51, got {crf!r}")
        if preset not in PRESETS:
            raise ValueError(f"preset: expected one of {', '.join(PRESETS)}, got {preset!r}")
        self.crf, self.preset = float(crf), preset

        ctx = av.CodecContext.create("libx264", "w")
        ctx.width, ctx.height = self.width, self.height
        ctx.pix_fmt = "yuv420p"
        ctx.framerate = self.rate
        ctx.time_base = 1 / self.rate
        ctx.gop_size = self.gop
        ctx.max_b_frames = 0
        ctx.thread_count = 1
        ctx.colorspace = ctx.color_primaries = ctx.color_trc = _BT709
        ctx.color_range = _RANGE_LIMITED
        # No global header flag: SPS/PPS are repeated in-band before every IDR frame.
        ctx.options = {
            "preset": preset, "tune": "zerolatency", "crf": f"{self.crf:g}",
            "x264-params": (f"keyint={self.gop}:min-keyint={self.gop}:scenecut=0:bframes=0:"
                            "rc-lookahead=0:sync-lookahead=0:threads=1:lookahead-threads=1:"
                            "sliced-threads=0:annexb=1"),
        }
        ctx.open()
        self._av = av
        self._ctx = ctx
        self._reformatter = VideoReformatter()
        self.frames = 0
        self._samples = 0
        self._flushed = False

    def _packets(self, packets) -> list[bytes]:
        out = [bytes(p) for p in packets]
        self._samples += len(out)
        return out

    def encode(self, frame: np.ndarray) -> list[bytes]:
        """Encode one (height, width, 3) uint8 RGB frame; the samples that are ready."""
        if self._flushed:
            raise RuntimeError("H264Encoder: encode() after flush()")
        a = np.asarray(frame)
        if a.shape != (self.height, self.width, 3):
            raise ValueError(f"frame: expected shape ({self.height}, {self.width}, 3) "
                             f"(height, width, RGB), got {a.shape}")
        if a.dtype != np.uint8:
            raise ValueError(f"frame: expected dtype uint8, got {a.dtype}")
        rgb = self._av.VideoFrame.from_ndarray(np.ascontiguousarray(a), format="rgb24")
        yuv = self._reformatter.reformat(rgb, format="yuv420p", dst_colorspace="itu709",
                                         dst_color_range="MPEG")
        yuv.pts = self.frames
        self.frames += 1
        return self._packets(self._ctx.encode(yuv))

    def flush(self) -> list[bytes]:
        """The remaining samples; the encoder takes no frames after this."""
        if self._flushed:
            return []
        self._flushed = True
        out = self._packets(self._ctx.encode(None))
        if self._samples != self.frames:
            raise RuntimeError(f"H264Encoder: {self.frames} frames gave {self._samples} "
                               f"samples (expected one per frame)")
        return out


def encode_segment(frames, width: int, height: int, fps: float, **kw) -> list[bytes]:
    """Annex B samples of ``frames`` (an iterable of (height, width, 3) uint8 RGB arrays)
    from a fresh :class:`H264Encoder` (``kw``: its keyword arguments), one per frame; the
    first is a keyframe with SPS/PPS, so segments concatenate in frame order."""
    enc = H264Encoder(width, height, fps, **kw)
    out: list[bytes] = []
    for f in frames:
        out.extend(enc.encode(f))
    out.extend(enc.flush())
    return out


def _check_samples(samples) -> list[bytes]:
    if isinstance(samples, (bytes, bytearray, str)):
        raise ValueError("samples: expected a sequence of bytes (one sample per frame), "
                         "got a single bytes object")
    out = list(samples)
    for i, s in enumerate(out):
        if not isinstance(s, (bytes, bytearray, memoryview)) or len(s) == 0:
            raise ValueError(f"samples[{i}]: expected non-empty bytes, got {type(s).__name__}")
    return [bytes(s) for s in out]


def write_mp4(path: str | Path, samples, fps: float, width: int, height: int) -> Path:
    """Remux Annex B samples (from :class:`H264Encoder`) into the MP4 file ``path``, without
    re-encoding: sample i at pts i / fps, keyframes marked as sync samples. The file is
    written next to ``path`` and renamed into place, so a failure leaves an existing file
    untouched. Returns the path."""
    import av

    p = Path(path)
    if p.suffix.lower() != ".mp4":
        raise ValueError(f"video path: expected a file name ending in .mp4, got {str(p)!r}")
    if p.is_dir():
        raise ValueError(f"video path {str(p)!r} is a directory; expected a .mp4 file name")
    if not p.parent.is_dir():
        raise ValueError(f"video path {str(p)!r}: folder {str(p.parent)!r} does not exist")
    rate = _rate(fps)
    width, height = _frame_size(width, height)
    samples = _check_samples(samples)
    if not samples:
        raise ValueError("samples: expected at least one sample, got none")
    if not is_keyframe(samples[0]):
        raise ValueError("samples[0]: expected a keyframe (IDR) to start the video")

    tmp = p.with_name(f".{p.stem}.{os.getpid()}.tmp.mp4")
    time_base = 1 / rate
    try:
        with av.open(str(tmp), "w", format="mp4") as out:
            # add_mux_stream: no codec context; the avcC extradata is taken from the SPS/PPS
            # of the first (key) sample.
            stream = out.add_mux_stream("h264", rate=rate, width=width, height=height)
            stream.time_base = time_base
            for i, s in enumerate(samples):
                pkt = av.Packet(s)
                pkt.stream = stream
                pkt.time_base = time_base
                pkt.pts = pkt.dts = i
                pkt.duration = 1
                pkt.is_keyframe = is_keyframe(s)
                out.mux(pkt)
        os.replace(tmp, p)
    finally:
        if tmp.exists():
            tmp.unlink()
    return p


def log_video_stream(recording, entity: str, times_s, samples, *,
                     batch_frames: int = 150) -> None:
    """Log Annex B samples as an H.264 ``rr.VideoStream`` on ``entity``: the codec statically,
    then sample i (flagged ``is_keyframe`` where it is one) at ``times_s[i]`` seconds on the
    duration timeline ``sim_time``, ``batch_frames`` samples per ``send_columns`` call.

    ``recording``: a ``rr.RecordingStream``, or None for the global recording. ``times_s``
    must be finite and non-decreasing, one per sample. (The static codec goes through the
    stream's batcher and the samples do not, so in the file the codec chunk may come after
    sample chunks; the viewer does not mind.)
    """
    import rerun as rr

    from armftc.viz.recording import TIMELINE

    if recording is not None and not isinstance(recording, rr.RecordingStream):
        raise ValueError(f"recording: expected a rerun.RecordingStream or None, got "
                         f"{type(recording).__name__}")
    if not isinstance(entity, str) or not entity.strip("/"):
        raise ValueError(f"entity: expected a non-empty entity path, got {entity!r}")
    if isinstance(batch_frames, bool) or not isinstance(batch_frames, (int, np.integer)) or \
            batch_frames < 1:
        raise ValueError(f"batch_frames: expected an integer >= 1, got {batch_frames!r}")
    samples = _check_samples(samples)
    t = np.asarray(times_s, dtype=float)
    if t.shape != (len(samples),):
        raise ValueError(f"times_s: expected one time per sample, shape ({len(samples)},), "
                         f"got {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ValueError("times_s: expected finite, non-decreasing times in seconds")

    rr.log(entity, rr.VideoStream(codec=rr.VideoCodec.H264), static=True, recording=recording)
    n = int(batch_frames)
    for a in range(0, len(samples), n):
        chunk = samples[a:a + n]
        rr.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t[a:a + n])],
                        columns=rr.VideoStream.columns(
                            sample=chunk, is_keyframe=[is_keyframe(s) for s in chunk]),
                        recording=recording)


def decode_samples(samples) -> list[np.ndarray]:
    """Decode Annex B samples, in order, into (H, W, 3) uint8 RGB frames (one fresh PyAV
    decoder; the colour conversion follows the stream's BT.709 signalling)."""
    import av

    dec = av.CodecContext.create("h264", "r")
    out = []
    for s in _check_samples(samples):
        out += [f.to_ndarray(format="rgb24") for f in dec.decode(av.Packet(s))]
    out += [f.to_ndarray(format="rgb24") for f in dec.decode(None)]
    return out
