"""H.264 of the chase camera: decoded back with PyAV's own decoder, remuxed to MP4, logged as
``rr.VideoStream`` and read back from the ``.rrd``. Synthetic frames, a few seconds in all."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

av = pytest.importorskip("av")

from armftc.viz.recording import TIMELINE, read_recording  # noqa: E402
from armftc.viz.video import (H264Encoder, encode_segment, is_keyframe, log_video_stream,  # noqa: E402
                          nal_unit_types, write_mp4)

W, H, FPS = 160, 120, 20
N = 25
BOX = 16        # side of the moving red box, px
STEP = 4        # its motion per frame, px


def synthetic(n: int = N, w: int = W, h: int = H) -> np.ndarray:
    """A colour gradient background (R across, G down, B constant) with a red box moving
    ``STEP`` px to the right per frame; frame i has the box's left edge at 8 + STEP * i."""
    y, x = np.mgrid[:h, :w]
    bg = np.stack([40 + 150 * x / w, 40 + 150 * y / h, np.full((h, w), 110.0)], axis=-1)
    out = np.empty((n, h, w, 3), dtype=np.uint8)
    for i in range(n):
        f = bg.copy()
        x0 = 8 + STEP * i
        f[h // 2 - BOX // 2:h // 2 + BOX // 2, x0:x0 + BOX] = (230, 20, 20)
        out[i] = f.round().astype(np.uint8)
    return out


def decode(samples) -> list[np.ndarray]:
    """Decode Annex B samples, in order, with one fresh PyAV h264 decoder."""
    dec = av.CodecContext.create("h264", "r")
    out = []
    for s in samples:
        out += [f.to_ndarray(format="rgb24") for f in dec.decode(av.Packet(s))]
    out += [f.to_ndarray(format="rgb24") for f in dec.decode(None)]
    return out


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def box_left(frame: np.ndarray) -> float:
    """Left edge of the red box: first column whose middle row is clearly red."""
    row = frame[H // 2].astype(int)
    red = (row[:, 0] > 180) & (row[:, 1] < 80) & (row[:, 2] < 80)
    return float(np.nonzero(red)[0][0])


@pytest.fixture(scope="module")
def frames() -> np.ndarray:
    return synthetic()


@pytest.fixture(scope="module")
def samples(frames) -> list[bytes]:
    return encode_segment(frames, W, H, FPS, gop_seconds=0.5)   # gop = 10 frames


# ----------------------------------------------------------------------------- encoding
def test_decodes_back_to_the_frames(frames, samples):
    dec = decode(samples)
    assert len(dec) == len(frames)
    for i, (a, b) in enumerate(zip(frames, dec)):
        assert b.shape == (H, W, 3)
        assert psnr(a, b) > 32.0, f"frame {i}: PSNR {psnr(a, b):.1f} dB"
        assert box_left(b) == pytest.approx(8 + STEP * i, abs=1)


def test_colours_survive_the_yuv_round_trip():
    """Flat red, green, blue and grey frames decode to the same colours (catches swapped
    channels, BGR for RGB, full/limited range or BT.601/709 mismatches)."""
    colours = [(220, 30, 30), (30, 200, 40), (20, 40, 210), (128, 128, 128)]
    frames = [np.full((48, 64, 3), c, dtype=np.uint8) for c in colours]
    dec = decode(encode_segment(frames, 64, 48, 10))
    assert len(dec) == len(colours)
    for c, d in zip(colours, dec):
        mean = d.reshape(-1, 3).mean(axis=0)
        np.testing.assert_allclose(mean, c, atol=4, err_msg=f"{c} decoded as {mean}")


def test_one_sample_per_frame_keyframes_every_gop(frames):
    enc = H264Encoder(W, H, FPS, gop_seconds=0.5)
    assert enc.gop == 10
    out = []
    for f in frames:
        got = enc.encode(f)
        assert len(got) == 1, "no lookahead: each frame gives its sample at once"
        out += got
    assert enc.flush() == []
    assert enc.frames == N
    keys = [i for i, s in enumerate(out) if is_keyframe(s)]
    assert keys == [0, 10, 20]
    for i, s in enumerate(out):
        t = nal_unit_types(s)
        if i in keys:
            # SPS and PPS in-band, before the IDR slice
            assert 7 in t and 8 in t and t.index(7) < t.index(5) and t.index(8) < t.index(5)
        else:
            assert 5 not in t and 7 not in t and 1 in t    # a non-IDR slice only


def test_keyframes_only_every_gop_even_at_scene_cuts(frames):
    """Scene-cut detection is off: a new picture mid-GOP gives no extra keyframe, so that
    segments and the seek index keep the same regular spacing."""
    cut = frames.copy()
    cut[5:] = 255 - cut[5:]                                              # cut at frame 5
    cut[15:] = np.random.default_rng(0).integers(0, 256, (H, W, 3), dtype=np.uint8)  # and 15
    out = encode_segment(cut, W, H, FPS, gop_seconds=0.5)
    assert [i for i, s in enumerate(out) if is_keyframe(s)] == [0, 10, 20]
    assert len(decode(out)) == N


def test_gop_rounds_to_whole_frames():
    assert H264Encoder(64, 48, 30, gop_seconds=2.0).gop == 60
    assert H264Encoder(64, 48, 12.5, gop_seconds=1.0).gop == 12   # round(12.5) -> 12
    assert H264Encoder(64, 48, 30, gop_seconds=0.001).gop == 1    # every frame a keyframe


def test_segments_encoded_apart_concatenate(frames, samples):
    """The parallel-worker case: two encoders, one segment each, joined in order."""
    a = encode_segment(frames[:12], W, H, FPS, gop_seconds=0.5)
    b = encode_segment(frames[12:], W, H, FPS, gop_seconds=0.5)
    assert len(a) == 12 and len(b) == N - 12
    assert is_keyframe(a[0]) and is_keyframe(b[0])
    assert [i for i, s in enumerate(a + b) if is_keyframe(s)] == [0, 10, 12, 22]
    dec = decode(a + b)
    assert len(dec) == N
    assert [box_left(d) for d in dec] == pytest.approx([8 + STEP * i for i in range(N)], abs=1)
    assert min(psnr(f, d) for f, d in zip(frames, dec)) > 32.0
    # no lookahead: a sample depends on its frame and the earlier ones only, so the first
    # segment is bit for bit the start of the single-encoder stream
    assert a == samples[:12]


def test_encoding_is_deterministic(frames, samples):
    again = encode_segment(frames, W, H, FPS, gop_seconds=0.5)
    assert again == samples
    other = encode_segment(frames, W, H, FPS, gop_seconds=0.5, crf=35)
    assert other != samples and sum(map(len, other)) < sum(map(len, samples))


def test_encoder_takes_no_frames_after_flush(frames):
    enc = H264Encoder(W, H, FPS)
    enc.encode(frames[0])
    assert len(enc.flush()) == 0 and enc.flush() == []
    with pytest.raises(RuntimeError, match="after flush"):
        enc.encode(frames[1])


# ----------------------------------------------------------------------------- MP4
@pytest.mark.parametrize("fps", [FPS, 12.5])
def test_write_mp4_reads_back(tmp_path, frames, samples, fps):
    path = write_mp4(tmp_path / "run.mp4", samples, fps, W, H)
    assert path == tmp_path / "run.mp4" and path.stat().st_size > sum(map(len, samples)) * 0.9
    assert not [p for p in tmp_path.iterdir() if p.name != "run.mp4"], "temporary file left"
    with av.open(str(path)) as c:
        st = c.streams.video[0]
        assert st.codec_context.name == "h264"
        assert (st.codec_context.width, st.codec_context.height) == (W, H)
        assert st.average_rate == Fraction(fps)
        assert st.frames == N
        pkts = [p for p in c.demux(st) if p.size]
    assert [i for i, p in enumerate(pkts) if p.is_keyframe] == [0, 10, 20]
    assert [float(p.pts * p.time_base) for p in pkts] == pytest.approx(
        [i / fps for i in range(N)])
    with av.open(str(path)) as c:
        mp4 = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    annexb = decode(samples)
    assert len(mp4) == N
    assert all(np.array_equal(a, b) for a, b in zip(mp4, annexb)), "re-encoded or reordered"


def test_write_mp4_failure_keeps_existing_file(tmp_path, samples):
    path = tmp_path / "run.mp4"
    path.write_bytes(b"old")
    with pytest.raises(ValueError, match="keyframe"):
        write_mp4(path, samples[1:], FPS, W, H)
    assert path.read_bytes() == b"old"
    (tmp_path / "dir.mp4").mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        write_mp4(tmp_path / "dir.mp4", samples, FPS, W, H)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.mp4", "run.mp4"]


# ----------------------------------------------------------------------------- Rerun
def _stream_rows(path, entity):
    """(times in s, samples, is_keyframe flags, static codec values) of a VideoStream."""
    import pyarrow as pa

    e = read_recording(path)[entity]
    times, blobs, keys, codecs = [], [], [], []
    for ch in e["chunks"]:
        rb = ch.to_record_batch()
        names = rb.schema.names
        if ch.is_static:
            codecs += [v for row in rb.column("VideoStream:codec").to_pylist() for v in row]
            assert "VideoStream:sample" not in names
            continue
        times += [v * 1e-9 for v in rb.column(TIMELINE).cast(pa.int64()).to_pylist()]
        blobs += [bytes(row[0]) for row in rb.column("VideoStream:sample").to_pylist()]
        keys += [row[0] for row in rb.column("VideoStream:is_keyframe").to_pylist()]
    return e, times, blobs, keys, codecs


@pytest.mark.usefixtures("strict_rerun")
def test_log_video_stream_reads_back(tmp_path, samples):
    import rerun as rr

    path = tmp_path / "video.rrd"
    rec = rr.RecordingStream("test")
    rec.save(path)
    times = 0.5 + np.arange(N) / FPS
    log_video_stream(rec, "camera/chase", times, samples, batch_frames=8)
    rec.flush()
    rec.disconnect()

    e, t, blobs, keys, codecs = _stream_rows(path, "camera/chase")
    assert e["rows"] == N and e["static"] == 1
    assert len([c for c in e["chunks"] if not c.is_static]) == 4      # ceil(25 / 8) batches
    assert e["times"] == pytest.approx(list(times), abs=1e-9)
    assert t == pytest.approx(list(times), abs=1e-9)                   # in logging order
    assert blobs == samples
    assert keys == [is_keyframe(s) for s in samples] and sum(keys) == 3
    assert codecs == [rr.VideoCodec.H264.value]


@pytest.mark.usefixtures("strict_rerun")
def test_log_video_stream_to_the_active_recording(tmp_path, samples):
    import rerun as rr

    path = tmp_path / "video.rrd"
    rec = rr.RecordingStream("test")
    rec.save(path)
    with rec:                      # recording=None: the active (here thread-local) recording
        log_video_stream(None, "/cam", np.arange(5) / FPS, samples[:5])
    rec.flush()
    rec.disconnect()
    _, t, blobs, _, codecs = _stream_rows(path, "cam")
    assert t == pytest.approx([i / FPS for i in range(5)]) and blobs == samples[:5]
    assert codecs == [rr.VideoCodec.H264.value]


# ----------------------------------------------------------------------------- bad input
FRAME = np.zeros((48, 64, 3), dtype=np.uint8)


@pytest.mark.parametrize("call, match", [
    (lambda tmp: H264Encoder(64, 48, 10).encode(FRAME[:, :, :2]), r"shape \(48, 64, 3\)"),
    (lambda tmp: H264Encoder(64, 48, 10).encode(FRAME.T), "shape"),
    (lambda tmp: H264Encoder(64, 48, 10).encode(FRAME.astype(np.float32)), "uint8"),
    (lambda tmp: H264Encoder(64, 48, 0), "fps"),
    (lambda tmp: H264Encoder(64, 48, -30.0), "fps"),
    (lambda tmp: H264Encoder(64, 48, float("nan")), "fps"),
    (lambda tmp: H264Encoder(63, 48, 10), "even"),
    (lambda tmp: H264Encoder(64, 47, 10), "even"),
    (lambda tmp: H264Encoder(64.0, 48, 10), "width"),
    (lambda tmp: H264Encoder(64, 48, 10, gop_seconds=0), "gop_seconds"),
    (lambda tmp: H264Encoder(64, 48, 10, crf=60), "crf"),
    (lambda tmp: H264Encoder(64, 48, 10, preset="quick"), "preset"),
    (lambda tmp: write_mp4(tmp / "run.avi", [b"\0\0\1\x65"], 10, 64, 48), r"\.mp4"),
    (lambda tmp: write_mp4(tmp / "nope" / "run.mp4", [b"\0\0\1\x65"], 10, 64, 48),
     "does not exist"),
    (lambda tmp: write_mp4(tmp / "run.mp4", [], 10, 64, 48), "at least one"),
    (lambda tmp: write_mp4(tmp / "run.mp4", [b"\0\0\1\x65"], 0, 64, 48), "fps"),
    (lambda tmp: write_mp4(tmp / "run.mp4", [b"\0\0\1\x65"], 10, 65, 48), "even"),
    (lambda tmp: write_mp4(tmp / "run.mp4", b"\0\0\1\x65", 10, 64, 48), "single bytes"),
    (lambda tmp: log_video_stream(None, "cam", [0.0, 0.1], [b"\0\0\1\x65"]), "one time"),
    (lambda tmp: log_video_stream(None, "cam", [0.1, 0.0], [b"a", b"b"]), "non-decreasing"),
    (lambda tmp: log_video_stream(None, "cam", [np.inf], [b"a"]), "finite"),
    (lambda tmp: log_video_stream(None, "", [0.0], [b"a"]), "entity"),
    (lambda tmp: log_video_stream("rec", "cam", [0.0], [b"a"]), "RecordingStream"),
    (lambda tmp: log_video_stream(None, "cam", [0.0], [b""]), r"samples\[0\]"),
    (lambda tmp: log_video_stream(None, "cam", [0.0], [b"a"], batch_frames=0), "batch_frames"),
])
def test_bad_input_raises_value_error(tmp_path, call, match):
    with pytest.raises(ValueError, match=match) as e:
        call(tmp_path)
    assert "\n" not in str(e.value)
    assert list(tmp_path.iterdir()) == []       # nothing written
