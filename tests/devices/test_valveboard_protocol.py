"""The valve board protocol: CRC-8 vectors, framing, codecs, and the firmware logic in Python."""

from __future__ import annotations

import pytest

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.valveboard.protocol import (
    CommandRejected,
    CrcMismatch,
    GarbageLine,
    MalformedLine,
    crc8,
    encode_command,
    encode_duty,
    encode_err,
    encode_ok,
    encode_ready,
    find_ready,
    frame,
    next_seq,
    parse_command,
    parse_ready,
    parse_reply,
    parse_status,
    unframe,
)
from softgrip_lab.testing.valveboard.board import BoardLogic

# --- CRC-8/SMBus -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "crc"),
    [
        (b"123456789", 0xF4),  # the catalogue's check value for CRC-8/SMBUS
        (b"", 0x00),
        (b"\x00", 0x00),
        (b"\x01", 0x07),  # one bit in: the polynomial itself
        (b"\x80", 0x89),
        (b"\xff", 0xF3),
    ],
)
def test_crc8_known_vectors(data, crc):
    assert crc8(data) == crc


def _crc8_bitwise(data: bytes) -> int:
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x07) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def test_crc8_table_matches_the_bitwise_definition_and_has_zero_residue():
    for n in range(256):
        data = bytes([n, (n * 7) & 0xFF, 0x41])
        assert crc8(data) == _crc8_bitwise(data)
        assert crc8(data + bytes([crc8(data)])) == 0  # residue 0: no final xor


# --- framing ---------------------------------------------------------------------------------


def test_frame_appends_space_star_and_two_uppercase_hex_digits():
    assert frame("D 17 F1=35.5 F2=0.0") == b"D 17 F1=35.5 F2=0.0 *CB\n"
    assert frame("V 18") == b"V 18 *8F\n"


def test_unframe_round_trip_and_lowercase_crc():
    assert unframe(frame("OK 5").rstrip(b"\n")) == "OK 5"
    assert unframe(b"V 18 *8f\r") == "V 18"


@pytest.mark.parametrize("line", [b"", b"hello", b"V 18 *8", b"V 18 *8FF", b"V 18 *GG", b"V 18*8F"])
def test_lines_without_a_checksum_are_garbage(line):
    with pytest.raises(GarbageLine):
        unframe(line)


def test_a_flipped_bit_is_a_crc_mismatch_and_every_parse_error_is_a_device_error():
    with pytest.raises(CrcMismatch) as info:
        unframe(b"V 19 *8F")
    assert isinstance(info.value, DeviceError)


def test_seq_wraps_at_65536():
    assert next_seq(65535) == 0
    assert next_seq(17) == 18


# --- host side -------------------------------------------------------------------------------


def test_duty_command_round_trips_through_the_board_parser():
    line = encode_duty(17, {"F1": 35.5, "F2": 0.0})
    cmd = parse_command(line.rstrip(b"\n"))
    assert (cmd.letter, cmd.seq, cmd.duty_tenths) == ("D", 17, {"F1": 355, "F2": 0})


@pytest.mark.parametrize(("letter", "args"), [("V", []), ("S", []), ("H", []), ("W", ["ms=250"])])
def test_other_commands_round_trip(letter, args):
    cmd = parse_command(encode_command(letter, 65535, args).rstrip(b"\n"))
    assert (cmd.letter, cmd.seq) == (letter, 65535)
    assert cmd.watchdog_ms == (250 if letter == "W" else None)


def test_replies_round_trip():
    ok = parse_reply(unframe(encode_ok(7, {"duty": "1.0,2.0", "wd": "idle"}).rstrip(b"\n")))
    assert (ok.ok, ok.seq, ok.fields) == (True, 7, {"duty": "1.0,2.0", "wd": "idle"})
    err = parse_reply(unframe(encode_err(8, "range").rstrip(b"\n")))
    assert (err.ok, err.seq, err.reason) == (False, 8, "range")
    anon = parse_reply(unframe(encode_err(None, "overflow").rstrip(b"\n")))
    assert (anon.seq, anon.reason) == (None, "overflow")


@pytest.mark.parametrize(
    "body", ["OK", "OK x", "OK 70000", "ERR 5", "ERR 5 crc extra", "NOPE 1", "OK 5 novalue"]
)
def test_malformed_replies(body):
    with pytest.raises(MalformedLine):
        parse_reply(body)


def test_ready_line_round_trip_even_behind_boot_noise():
    raw = encode_ready("1.0", ("F1", "F2"), 300)
    assert raw.startswith(b"\r\n")
    ready = parse_ready(unframe(raw.strip()))
    assert (ready.firmware, ready.channels, ready.watchdog_ms) == ("1.0", ("F1", "F2"), 300)
    assert find_ready(b"\xfe\x00junk" + raw.strip()) == ready
    assert find_ready(b"READY softgrip-valve-board 1.0 channels=F1,F2 watchdog_ms=300 *00") is None
    assert find_ready(frame("READY other-board 1.0 channels=F1 watchdog_ms=300").strip()) is None


def test_status_reply_names_its_duties():
    reply = parse_reply("OK 3 duty=35.5,0.0 wd=armed watchdog_ms=300 fw=1.0 channels=F1,F2 new=1")
    st = parse_status(reply)
    assert (st.duty, st.watchdog, st.watchdog_ms, st.firmware) == (
        {"F1": 35.5, "F2": 0.0},
        "armed",
        300,
        "1.0",
    )


@pytest.mark.parametrize(
    "fields",
    [
        "duty=1.0,2.0 wd=idle watchdog_ms=300 fw=1.0 channels=F1",
        "duty=1.0,2.0 wd=idle watchdog_ms=300 fw=1.0 channels=F1,F1",
        "duty=1.0 wd=asleep watchdog_ms=300 fw=1.0 channels=F1",
        "duty=1.0 wd=idle fw=1.0 channels=F1",
        "duty=x wd=idle watchdog_ms=300 fw=1.0 channels=F1",
    ],
)
def test_inconsistent_status_replies_are_malformed(fields):
    with pytest.raises(MalformedLine):
        parse_status(parse_reply(f"OK 3 {fields}"))


# --- board side: parse errors and their reasons ----------------------------------------------


@pytest.mark.parametrize(
    ("line", "reason", "seq"),
    [
        (b"D 17 F1=35.5 *00", "crc", 17),
        (b"D 17 F1=35.5", "syntax", 17),
        (frame("X 3").strip(), "syntax", 3),
        (frame("DV 3").strip(), "syntax", 3),
        (frame("D x").strip(), "syntax", None),
        (frame("D 65536 F1=1").strip(), "syntax", None),
        (frame("D 4").strip(), "syntax", 4),
        (frame("D 4 F1").strip(), "syntax", 4),
        (frame("D 4 =3").strip(), "syntax", 4),
        (frame("D 4 F1=1.25").strip(), "syntax", 4),
        (frame("D 4 F1=-1").strip(), "syntax", 4),
        (frame("D 4 F1=1000").strip(), "syntax", 4),
        (frame("D 4 F1=1 F1=2").strip(), "syntax", 4),
        (frame("D 4  F1=1").strip(), "syntax", 4),
        (frame("V 4 now").strip(), "syntax", 4),
        (frame("W 4 s=300").strip(), "syntax", 4),
        (frame("W 4 ms=300 ms=300").strip(), "syntax", 4),
        (b"V 4 " + b"x" * 60 + b" *00", "overflow", None),
    ],
)
def test_bad_commands_are_rejected_with_a_reason(line, reason, seq):
    with pytest.raises(CommandRejected) as info:
        parse_command(line)
    assert (info.value.reason, info.value.seq) == (reason, seq)


# --- the firmware's logic --------------------------------------------------------------------


def _ask(board: BoardLogic, line: bytes, now: float = 0.0) -> str:
    [(_, reply)] = board.feed(line, now)
    return unframe(reply.strip())


def test_duty_status_and_vent():
    board = BoardLogic()
    board.boot(0.0)
    assert _ask(board, encode_duty(1, {"F1": 35.5})) == "OK 1"
    assert board.duties() == {"F1": 35.5, "F2": 0.0}
    assert _ask(board, encode_command("S", 2)) == (
        "OK 2 duty=35.5,0.0 wd=armed watchdog_ms=300 fw=1.0 channels=F1,F2"
    )
    assert _ask(board, encode_command("V", 3)) == "OK 3"
    assert (board.duties(), board.watchdog) == ({"F1": 0.0, "F2": 0.0}, "idle")


def test_a_refused_duty_command_changes_nothing():
    board = BoardLogic()
    board.boot(0.0)
    _ask(board, encode_duty(1, {"F1": 10.0, "F2": 20.0}))
    assert _ask(board, encode_duty(2, {"F1": 50.0, "F3": 1.0})) == "ERR 2 channel"
    assert _ask(board, encode_command("D", 3, ["F1=50.0", "F2=100.1"])) == "ERR 3 range"
    assert board.duties() == {"F1": 10.0, "F2": 20.0}


def test_the_watchdog_trips_only_while_armed_and_latches_until_vent():
    board = BoardLogic(watchdog_ms=300)
    board.boot(0.0)
    assert not board.tick(10.0)  # idle: nothing to vent
    _ask(board, encode_duty(1, {"F1": 40.0}), now=10.0)
    assert not board.tick(10.29)
    _ask(board, encode_command("H", 2), now=10.29)  # a heartbeat feeds it
    assert not board.tick(10.55)
    assert board.tick(10.65)
    assert (board.duties()["F1"], board.watchdog) == (0.0, "tripped")
    assert _ask(board, encode_duty(3, {"F1": 40.0}), now=10.7) == "ERR 3 tripped"
    status = _ask(board, encode_command("S", 4), now=10.7)
    assert status.endswith("wd=tripped watchdog_ms=300 fw=1.0 channels=F1,F2")
    assert _ask(board, encode_command("V", 5), now=10.7) == "OK 5"
    assert _ask(board, encode_duty(6, {"F1": 40.0}), now=10.7) == "OK 6"


def test_refused_commands_do_not_feed_the_watchdog():
    board = BoardLogic(watchdog_ms=300)
    board.boot(0.0)
    _ask(board, encode_duty(1, {"F1": 40.0}), now=0.0)
    _ask(board, encode_duty(2, {"F9": 1.0}), now=0.25)
    assert board.tick(0.35)


def test_watchdog_period_is_configurable_and_reset_by_boot():
    board = BoardLogic(watchdog_ms=300)
    board.boot(0.0)
    assert _ask(board, encode_command("W", 1, ["ms=1000"])) == "OK 1"
    assert _ask(board, encode_command("W", 2, ["ms=49"])) == "ERR 2 range"
    assert _ask(board, encode_command("W", 3, ["ms=99999"])) == "ERR 3 range"
    _ask(board, encode_duty(4, {"F2": 5.0}), now=0.0)
    assert not board.tick(0.9)
    assert board.tick(1.1)
    board.boot(2.0)
    assert board.watchdog_ms == 300


def test_line_assembly_drops_cr_ignores_blank_lines_and_answers_overlong_lines_once():
    board = BoardLogic()
    board.boot(0.0)
    line = encode_command("H", 9)
    replies = board.feed(b"\n\r\n" + line[:4] + b"\r" + line[4:-1] + b"\r\n", 0.0)
    assert [unframe(r.strip()) for _, r in replies] == ["OK 9"]
    replies = board.feed(b"H 1 " + b"y" * 200 + b"\n" + encode_command("H", 10), 0.0)
    assert [unframe(r.strip()) for _, r in replies] == ["ERR - overflow", "OK 10"]


def test_boot_vents_and_announces_itself():
    board = BoardLogic(channels=("A", "B", "C"), firmware="9.9", watchdog_ms=500)
    board.boot(0.0)
    _ask(board, encode_duty(1, {"A": 1.0}))
    ready = board.boot(1.0)
    assert find_ready(ready.strip()) is not None
    assert board.duties() == {"A": 0.0, "B": 0.0, "C": 0.0}
    assert b"channels=A,B,C watchdog_ms=500" in ready
