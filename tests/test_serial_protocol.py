"""The serial protocol (docs/protocol.md): COBS, CRC-16/XMODEM, frames, and the stream decoder
under random bytes and corrupted streams."""

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from biped_adrc.plugins.transports.arduino import protocol as P

FIELDS = {
    P.HELLO: st.tuples(st.integers(0, 255)),
    P.HELLO_ACK: st.tuples(*[st.integers(0, 255)] * 4, st.integers(0, 2**32 - 1)),
    P.COMMAND: st.tuples(*[st.integers(-2**15, 2**15 - 1)] * 6),
    P.COMMAND_QUIET: st.tuples(*[st.integers(-2**15, 2**15 - 1)] * 6),
    P.POLL: st.tuples(),
    P.STATE: st.tuples(*[st.integers(0, 2**16 - 1)] * 6, st.integers(0, 2**32 - 1), st.integers(0, 255),
                       st.integers(0, 2**16 - 1), st.integers(0, 255)),
}
frames = st.sampled_from(sorted(FIELDS)).flatmap(
    lambda t: st.tuples(st.integers(0, 255), st.just(t), FIELDS[t]))
# Mid-scale counts (512 = 0x0200) and zero flags put many zeros, hence many COBS codes, in a STATE.
states = st.tuples(st.integers(0, 255), st.just(P.STATE), st.tuples(
    *[st.sampled_from([0, 1, 255, 256, 512, 513, 1023]) | st.integers(0, 1023)] * 6,
    st.integers(0, 2**32 - 1), st.integers(0, 15), st.integers(0, 2**16 - 1), st.integers(0, 255)))


def wire_of(frame_specs):
    """The wire bytes of frames (seq, type, fields) and each frame's [start, end) span, delimiter included."""
    out, spans = bytearray(), []
    for seq, ftype, fields in frame_specs:
        w = P.encode(seq, ftype, *fields)
        spans.append((len(out), len(out) + len(w)))
        out += w
    return bytes(out), spans


def cobs_code_positions(wire_frame: bytes) -> set[int]:
    """Indices of the COBS code bytes of one encoded frame (its delimiter excluded)."""
    codes, i = set(), 0
    while i < len(wire_frame) - 1:
        codes.add(i)
        i += wire_frame[i]
    return codes


def decode_all(data: bytes, chunks=None):
    dec = P.StreamDecoder()
    got = []
    for piece in (chunks or [data]):
        got += dec.feed(piece)
        assert len(dec._buf) <= P.MAX_FRAME
    return got, dec


# --- CRC, COBS, frames --------------------------------------------------------------------------

def test_crc_is_crc16_xmodem():
    assert P.crc16(b"123456789") == 0x31C3          # the catalogued check value of CRC-16/XMODEM
    assert P.crc16(b"") == 0


@pytest.mark.parametrize("raw, encoded", [
    (b"\x00", b"\x01\x01"),
    (b"\x00\x00", b"\x01\x01\x01"),
    (b"\x11\x22\x00\x33", b"\x03\x11\x22\x02\x33"),
    (b"\x11\x22\x33\x44", b"\x05\x11\x22\x33\x44"),
    (b"\x11\x00\x00\x00", b"\x02\x11\x01\x01\x01"),
    (bytes(range(1, 255)), b"\xff" + bytes(range(1, 255)) + b"\x01"),
])
def test_cobs_known_vectors(raw, encoded):
    # Cheshire & Baker's examples (as tabulated in the COBS literature).
    assert P.cobs_encode(raw) == encoded
    assert P.cobs_decode(encoded) == raw


@given(st.binary(max_size=600))
def test_cobs_round_trip_and_no_zero(data):
    enc = P.cobs_encode(data)
    assert 0 not in enc
    assert P.cobs_decode(enc) == data


@given(frames)
def test_frame_round_trip(spec):
    seq, ftype, fields = spec
    wire = P.encode(seq, ftype, *fields)
    assert wire[-1] == 0 and 0 not in wire[:-1]
    assert len(wire) == P.wire_length(ftype) and len(wire) - 1 <= P.MAX_FRAME
    assert P.decode(wire[:-1]) == P.Frame(seq, ftype, tuple(fields))


def test_decode_rejects_what_docs_protocol_says():
    good = P.encode(7, P.COMMAND, 1, -2, 3, -4, 5, -6)
    body = P.cobs_decode(good[:-1])
    bad_crc = body[:-1] + bytes([body[-1] ^ 1])
    unknown = bytes([7, 0x03]) + body[2:-2]          # 0x03 is no type of version 2 either
    unknown += P.crc16(unknown).to_bytes(2, "big")
    short = bytes([7, P.COMMAND]) + body[2:-4]
    short += P.crc16(short).to_bytes(2, "big")
    for body_bad in (bad_crc, unknown, short, b"\x07\x02"):
        with pytest.raises(P.FrameError):
            P.decode(P.cobs_encode(body_bad))
    with pytest.raises(P.FrameError):
        P.decode(b"\x05\x01\x02")                       # a COBS code past the end
    with pytest.raises(P.FrameError):
        P.decode(b"\x01" * (P.MAX_FRAME + 1))            # longer than any frame


def test_duties_are_clamped_and_nan_is_zero():
    assert P.duties([float("nan"), float("inf"), -float("inf"), 7.0, -0.1234, 0.0005]) == (0, 1000, -1000, 1000, -123, 0)


# --- the stream decoder -------------------------------------------------------------------------

# Random streams: arbitrary bytes, long runs without a delimiter, delimiters and valid frames.
streams = st.lists(st.binary(max_size=60)
                   | st.binary(min_size=20, max_size=120).map(lambda b: b.replace(b"\x00", b"\x01"))
                   | st.just(b"\x00")
                   | frames.map(lambda f: P.encode(f[0], f[1], *f[2])), max_size=15).map(b"".join)


@settings(max_examples=300)
@given(streams, st.data())
def test_random_bytes_never_raise_stay_bounded_and_are_all_accounted(data, draw):
    cuts = sorted(draw.draw(st.lists(st.integers(0, len(data)), max_size=8)))
    chunks = [data[a:b] for a, b in zip([0, *cuts], [*cuts, len(data)])]
    got, dec = decode_all(data, chunks)
    # Every delimited, non-empty piece is either a frame or one rejection; nothing else.
    pieces = [p for p in data.split(b"\x00")[:-1] if p]
    assert len(got) + dec.rejected == len(pieces)
    assert dec.overflows == sum(len(p) > P.MAX_FRAME for p in pieces) + (len(data.split(b"\x00")[-1]) > P.MAX_FRAME)
    # The same stream fed at once gives the same frames (chunking does not matter).
    whole, dec1 = decode_all(data)
    assert whole == got and dec1.rejected == dec.rejected


@given(st.lists(frames, min_size=1, max_size=12), st.data())
def test_valid_streams_decode_exactly_in_any_chunking(specs, draw):
    wire, _ = wire_of(specs)
    cuts = sorted(draw.draw(st.lists(st.integers(0, len(wire)), max_size=10)))
    chunks = [wire[a:b] for a, b in zip([0, *cuts], [*cuts, len(wire)])]
    got, dec = decode_all(wire, chunks)
    assert got == [P.Frame(s, t, tuple(f)) for s, t, f in specs]
    assert dec.rejected == 0 and dec.overflows == 0


def _check_corrupted(specs, wire, spans, bad: set[int], corrupted: bytes):
    """Frames whose bytes (and the delimiter before them) are untouched are all recovered;
    the result is bounded and nothing raised. Returns (decoded frames, originals)."""
    originals = [P.Frame(s, t, tuple(f)) for s, t, f in specs]
    got, dec = decode_all(corrupted, [corrupted[i:i + 7] for i in range(0, len(corrupted), 7)])
    first_bad = min(bad)
    intact = []
    for (a, b), frame in zip(spans, originals):
        # a position is "touched" if it or anything inserted before it was changed
        if b <= first_bad or all(not (a - 1 <= p < b) for p in bad):
            intact.append(frame)
    for frame in intact:
        assert frame in got
    return got, originals


@settings(max_examples=300, derandomize=True)
@given(st.lists(states, min_size=2, max_size=6), st.data())
def test_single_byte_corruption_of_data_is_always_rejected_and_the_rest_resyncs(specs, draw):
    """A changed data byte (not a COBS code, not a delimiter) is a single-byte error in the
    body: CRC-16 detects every error burst up to 16 bits, so this never slips through."""
    wire, spans = wire_of(specs)
    k = draw.draw(st.integers(0, len(specs) - 1))
    a, b = spans[k]
    data_pos = sorted(set(range(a, b - 1)) - {a + c for c in cobs_code_positions(wire[a:b])})
    if not data_pos:
        return
    pos = draw.draw(st.sampled_from(data_pos))
    value = draw.draw(st.integers(1, 255).filter(lambda v: v != wire[pos]))
    corrupted = wire[:pos] + bytes([value]) + wire[pos + 1:]
    got, originals = _check_corrupted(specs, wire, spans, {pos}, corrupted)
    assert got == [f for i, f in enumerate(originals) if i != k]       # exactly the corrupted one is missing


@settings(max_examples=300, derandomize=True)
@given(st.lists(states, min_size=2, max_size=6), st.data())
def test_any_single_byte_corruption_is_rejected_and_the_rest_resyncs(specs, draw):
    """Any byte, to any value: a COBS code (moves the frame's zeros), a delimiter (merges two
    frames), a new 0x00 (splits one). A changed code makes a multi-byte body error, which
    CRC-16 misses with probability ~2^-16 once it reaches the check; measured over all
    1.9 million single-byte corruptions of 300 random STATE frames, none was accepted."""
    wire, spans = wire_of(specs)
    pos = draw.draw(st.integers(0, len(wire) - 1))
    value = draw.draw(st.integers(0, 255).filter(lambda v: v != wire[pos]))
    corrupted = wire[:pos] + bytes([value]) + wire[pos + 1:]
    got, originals = _check_corrupted(specs, wire, spans, {pos}, corrupted)
    assert all(f in originals for f in got)


def test_every_single_byte_corruption_of_some_states_is_rejected():
    rng = random.Random(3)
    for _ in range(6):
        adc = [rng.choice([0, 512, 1023, rng.randrange(1024)]) for _ in range(6)]
        wire = P.encode(rng.randrange(256), P.STATE, *adc, rng.randrange(2**32), 0, 0, rng.randrange(256))
        for pos in range(len(wire) - 1):
            for value in range(256):
                if value != wire[pos]:
                    corrupted = wire[:pos] + bytes([value]) + wire[pos + 1:]
                    got, dec = decode_all(corrupted)
                    assert got == [] and dec.rejected >= 1


@settings(max_examples=200)
@given(st.lists(states, min_size=3, max_size=8), st.data())
def test_bursts_drops_and_insertions_never_raise_stay_bounded_and_resync(specs, draw):
    wire, spans = wire_of(specs)
    start = draw.draw(st.integers(0, len(wire) - 1))
    kind = draw.draw(st.sampled_from(["burst", "drop", "insert"]))
    if kind == "burst":
        noise = draw.draw(st.binary(min_size=1, max_size=60))
        corrupted = wire[:start] + noise + wire[start + len(noise):]
        bad = set(range(start, min(start + len(noise), len(wire))))
    elif kind == "drop":
        n = draw.draw(st.integers(1, 40))
        corrupted = wire[:start] + wire[start + n:]
        bad = set(range(start, start + n))
        # After a drop the positions shift: only frames before it are compared by position.
        got, _ = decode_all(corrupted)
        originals = [P.Frame(s, t, tuple(f)) for s, t, f in specs]
        for (a, b), frame in zip(spans, originals):
            if b <= start or a - 1 >= start + n:
                assert frame in got
        return
    else:
        noise = draw.draw(st.binary(min_size=1, max_size=60))
        corrupted = wire[:start] + noise + wire[start:]
        bad = {start}
    _check_corrupted(specs, wire, spans, bad, corrupted)


def test_corrupted_frames_are_rejected_at_the_rate_crc16_promises():
    """20 000 STATEs, each hit by a random burst of 2..8 random bytes: the decoder may only
    accept a corrupted frame at the CRC's 2^-16 (expected < 0.4 here)."""
    rng = random.Random(11)
    accepted = rejected = 0
    dec = P.StreamDecoder()
    for _ in range(20_000):
        adc = [rng.choice([512, rng.randrange(1024)]) for _ in range(6)]
        wire = bytearray(P.encode(rng.randrange(256), P.STATE, *adc, rng.randrange(2**32), 0, 0, 0))
        n = rng.randint(2, 8)
        at = rng.randrange(len(wire) - n)
        before = bytes(wire)
        for i in range(at, at + n):
            wire[i] = rng.randrange(1, 256)              # keep the frame's own delimiter
        if bytes(wire) == before:
            continue
        r0 = dec.rejected
        got = dec.feed(bytes(wire))
        accepted += sum(f.type == P.STATE for f in got)
        rejected += dec.rejected > r0
    assert rejected > 19_000
    assert accepted <= 3
