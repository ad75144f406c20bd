"""Load-cell codec vs frames built by hand from the manuals' layouts (not from our encoder)."""

from __future__ import annotations

import struct

import pytest

from softgrip_lab.devices.loadcell import codec
from softgrip_lab.devices.loadcell.codec import CodecError

# --- RDT (Net F/T manual: request header 0x1234, command, sample count; 36-byte records) -------


def test_rdt_start_request_bytes() -> None:
    assert codec.encode_rdt_request(codec.RDT_START, 0) == bytes.fromhex("1234 0002 00000000")


def test_rdt_bias_and_stop_requests() -> None:
    assert codec.encode_rdt_request(codec.RDT_BIAS) == bytes.fromhex("1234 0042 00000000")
    assert codec.encode_rdt_request(codec.RDT_STOP) == bytes.fromhex("1234 0000 00000000")
    assert codec.encode_rdt_request(codec.RDT_START, 1000) == bytes.fromhex("1234 0002 000003e8")


def test_rdt_request_decoding_checks_header_and_length() -> None:
    assert codec.decode_rdt_request(bytes.fromhex("1234 0002 00000005")) == (2, 5)
    with pytest.raises(CodecError, match="header 0x4321"):
        codec.decode_rdt_request(bytes.fromhex("4321 0002 00000000"))
    with pytest.raises(CodecError, match="7 bytes"):
        codec.decode_rdt_request(bytes.fromhex("1234 0002 000000"))


def test_rdt_record_decoding_big_endian_signed() -> None:
    # RDT sequence 7, F/T sequence 9, status 0x80000004, Fx=+1 N .. Tz=-0.25 N m at 1e6 counts
    packet = struct.pack(">III6i", 7, 9, 0x80000004, 1_000_000, -2_500_000, 3, -4, 5, -250_000)
    assert len(packet) == 36
    rec = codec.decode_rdt_record(packet)
    assert (rec.rdt_sequence, rec.ft_sequence, rec.status) == (7, 9, 0x80000004)
    assert rec.counts == (1_000_000, -2_500_000, 3, -4, 5, -250_000)
    values = codec.scale_counts(rec.counts, 1e6, 1e6)
    assert values[0] == 1.0 and values[1] == -2.5 and values[5] == -0.25


def test_rdt_record_raw_bytes() -> None:
    # -1 as int32 big-endian is ff ff ff ff; the status word is unsigned
    packet = bytes.fromhex("00000001 00000002 ffffffff" + "ffffffff" + "00000000" * 5)
    rec = codec.decode_rdt_record(packet)
    assert rec.status == 0xFFFFFFFF and rec.counts[0] == -1


@pytest.mark.parametrize("size", [0, 35, 37, 72])
def test_rdt_record_wrong_length_rejected(size: int) -> None:
    with pytest.raises(CodecError, match=f"{size} bytes"):
        codec.decode_rdt_record(bytes(size))


def test_rdt_record_encoding_matches_struct_layout() -> None:
    rec = codec.RdtRecord(1, 2, 0, (10, -20, 30, -40, 50, -60))
    assert codec.encode_rdt_record(rec) == struct.pack(">III6i", 1, 2, 0, 10, -20, 30, -40, 50, -60)


def test_scaling_uses_force_and_torque_counts_separately() -> None:
    assert codec.scale_counts((100, 200, 300, 10, 20, 30), 100, 10) == (1, 2, 3, 1, 2, 3)
    assert codec.to_counts((1, 2, 3, 1, 2, 3), 100, 10) == (100, 200, 300, 10, 20, 30)


# --- Net F/T CAN port (manual section 15: little endian, base+5 / base+6) -----------------------


def test_netft_can_commands_are_one_byte() -> None:
    assert codec.encode_netft_can_command(codec.NETFT_CAN_REQUEST_SHORT) == b"\x02"
    assert codec.encode_netft_can_command(codec.NETFT_CAN_BIAS) == b"\x04"


def test_netft_short_a_little_endian() -> None:
    # the manual's example: 0x56 0x02 is 0x0256; Fx, Tx, Fy, Ty in that order
    data = bytes([0x56, 0x02, 0xFF, 0xFF, 0x00, 0x80, 0x10, 0x00])
    assert codec.decode_netft_short_a(data) == (0x0256, -1, -32768, 16)


def test_netft_short_b_and_axis_order() -> None:
    b = codec.decode_netft_short_b(bytes([0x9C, 0xFF, 0x64, 0x00, 0x04, 0x80, 0x39, 0x30]))
    assert (b.fz, b.tz, b.status, b.sample) == (-100, 100, 0x8004, 12345)
    a = (1, 4, 2, 5)  # Fx, Tx, Fy, Ty
    assert codec.netft_short_counts(a, b) == (1, 2, -100, 4, 5, 100)


def test_netft_short_frames_need_eight_bytes() -> None:
    with pytest.raises(CodecError, match="base\\+5.*7 data bytes"):
        codec.decode_netft_short_a(bytes(7))
    with pytest.raises(CodecError, match="base\\+6.*0 data bytes"):
        codec.decode_netft_short_b(b"")


def test_netft_short_encoding_layout_and_saturation() -> None:
    a, b = codec.encode_netft_short((1, 2, 3, 4, 5, 70_000), status=0x0001, sample=0x1_0002)
    assert a == struct.pack("<hhhh", 1, 4, 2, 5)
    assert b == struct.pack("<hhHH", 3, 32767, 1, 2)


# --- NETCANOEM (ID = base << 4 | opcode; big endian) --------------------------------------------


def test_oem_ids() -> None:
    assert codec.oem_id(0x7F, 0x0) == 0x7F0
    assert codec.oem_id(0x0A, 0x7) == 0x0A7
    assert codec.oem_split_id(0x0A3) == (0x0A, 0x3)


def test_oem_gauges_big_endian_interleaved() -> None:
    a = codec.decode_oem_sg_a(bytes.fromhex("8001 0001 fffe 7fff"))  # status, SG0, SG2, SG4
    b = codec.decode_oem_sg_b(bytes.fromhex("0100 8000 0003"))  # SG1, SG3, SG5
    assert a[0] == 0x8001
    assert codec.oem_gauges(a, b) == (1, 256, -2, -32768, 32767, 3)


def test_oem_gauge_frame_lengths() -> None:
    with pytest.raises(CodecError, match="opcode 0"):
        codec.decode_oem_sg_a(bytes(6))
    with pytest.raises(CodecError, match="opcode 1"):
        codec.decode_oem_sg_b(bytes(8))


def test_oem_matrix_part_is_two_big_endian_floats() -> None:
    assert codec.decode_oem_pair(bytes.fromhex("3f800000 c0000000")) == (1.0, -2.0)


def test_oem_counts_per_unit() -> None:
    assert codec.decode_oem_counts(bytes.fromhex("000f4240 000003e8")) == (1_000_000, 1000)
    assert codec.encode_oem_counts(1_000_000, 1000) == bytes.fromhex("000f4240 000003e8")


def test_oem_row_and_gauge_encoding_match_layout() -> None:
    parts = codec.encode_oem_row([1.0, -2.0, 0.5, 0.0, 4.0, -0.25])
    assert parts == (
        struct.pack(">ff", 1.0, -2.0),
        struct.pack(">ff", 0.5, 0.0),
        struct.pack(">ff", 4.0, -0.25),
    )
    a, b = codec.encode_oem_gauges(0, [0, 1, 2, 3, 4, 5])
    assert a == struct.pack(">Hhhh", 0, 0, 2, 4) and b == struct.pack(">hhh", 1, 3, 5)


def test_oem_wrench_is_matrix_times_gauges_over_counts() -> None:
    identity = [[1.0 if i == j else 0.0 for j in range(6)] for i in range(6)]
    identity[0][1] = 0.5  # Fx picks up half of SG1
    w = codec.oem_wrench(identity, [100, 200, -300, 40, 50, -60], 100, 10)
    assert w == pytest.approx((2.0, 2.0, -3.0, 4.0, 5.0, -6.0))


# --- status words -------------------------------------------------------------------------------


def test_oem_status_meanings() -> None:
    assert codec.describe_oem_status(0x8001) == "watchdog reset, any error"
    assert "supply voltage too low" in codec.describe_oem_status(1 << 5)
    assert codec.describe_oem_status(1 << 9) == "bit 9 (reserved)"


def test_netft_status_names_the_bits() -> None:
    text = codec.describe_netft_status(0x80000004)
    assert "bits 31, 2" in text
