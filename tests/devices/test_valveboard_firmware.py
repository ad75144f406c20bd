"""The Arduino sketch, compiled for this machine against a stub Arduino.h, behaves like BoardLogic.

No AVR toolchain is needed: a host C++ compiler builds ``valve_board.ino`` with a fake clock,
fake pins and a fake Serial (with AddressSanitizer and UBSan where available), and a harness
replays scripted input. Every reply must equal, byte for byte, what the Python firmware logic
(which the emulator serves) answers to the same input at the same fake time.
"""

from __future__ import annotations

import random
import shutil
import subprocess
from pathlib import Path

import pytest

from softgrip_lab.devices.valveboard.protocol import encode_command, encode_duty, frame
from softgrip_lab.testing.valveboard.board import BoardLogic

REPO = Path(__file__).resolve().parents[2]
SKETCH = REPO / "examples" / "firmware" / "valve_board" / "valve_board.ino"
CXX = shutil.which("g++") or shutil.which("clang++")

STUB = r"""
#pragma once
#include <stdint.h>
#include <stddef.h>
#include <stdio.h>
#include <string>
#define HIGH 0x1
#define LOW 0x0
#define OUTPUT 0x1
void pinMode(uint8_t pin, uint8_t mode);
void digitalWrite(uint8_t pin, uint8_t level);
unsigned long millis();
unsigned long micros();
struct FakeSerial {
  std::string rx;
  size_t pos = 0;
  void begin(unsigned long) {}
  int available() { return (int)(rx.size() - pos); }
  int read() { return pos < rx.size() ? (unsigned char)rx[pos++] : -1; }
  size_t write(const uint8_t *b, size_t n) { fwrite(b, 1, n, stdout); return n; }
};
extern FakeSerial Serial;
"""

# Script on stdin, one op per line; "#\n" on stdout after each op:
#   x HEX   bytes to the board, then one loop()
#   t MS    MS milliseconds pass, one loop() per millisecond
#   p MS    MS milliseconds pass in 50 us steps: "#pwm PIN=HIGH_FRACTION/RISING_EDGES ..."
HARNESS = r"""
#include <Arduino.h>
#include <stdlib.h>
#include <string.h>
FakeSerial Serial;
static unsigned long long fakeUs = 0;
static uint8_t pins[64];
void pinMode(uint8_t, uint8_t) {}
void digitalWrite(uint8_t pin, uint8_t level) { pins[pin] = level; }
unsigned long millis() { return (unsigned long)(fakeUs / 1000); }
unsigned long micros() { return (unsigned long)fakeUs; }
void setup();
void loop();
static int hexval(char c) { return c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10; }
int main() {
  setup();
  printf("#\n");
  static char cmd[1 << 16];
  while (fgets(cmd, sizeof cmd, stdin)) {
    size_t n = strlen(cmd);
    if (n && cmd[n - 1] == '\n') cmd[--n] = '\0';
    if (cmd[0] == 'x') {
      for (size_t i = 2; i + 1 < n; i += 2)
        Serial.rx += (char)(hexval(cmd[i]) * 16 + hexval(cmd[i + 1]));
      loop();
    } else if (cmd[0] == 't') {
      long ms = atol(cmd + 2);
      for (long i = 0; i < ms; i++) { fakeUs += 1000; loop(); }
    } else if (cmd[0] == 'p') {
      long ms = atol(cmd + 2), steps = ms * 20, high[64] = {0}, edges[64] = {0};
      uint8_t last[64];
      memcpy(last, pins, sizeof last);
      for (long i = 0; i < steps; i++) {
        fakeUs += 50;
        loop();
        for (int p = 0; p < 64; p++) {
          high[p] += pins[p];
          edges[p] += pins[p] && !last[p];
          last[p] = pins[p];
        }
      }
      printf("#pwm");
      for (int p = 0; p < 64; p++)
        if (high[p]) printf(" %d=%.4f/%ld", p, (double)high[p] / steps, edges[p]);
      printf("\n");
    }
    printf("#\n");
    fflush(stdout);
  }
  return 0;
}
"""


def _compile(out: Path, sanitize: bool) -> subprocess.CompletedProcess:
    (out / "stub").mkdir(exist_ok=True)
    (out / "stub" / "Arduino.h").write_text(STUB)
    (out / "harness.cpp").write_text(HARNESS)
    flags = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"] if sanitize else []
    cmd = [
        CXX,
        "-std=gnu++11",
        "-O1",
        "-g",
        "-Wall",
        "-Wextra",
        "-Werror",
        *flags,
        f"-I{out / 'stub'}",
        "-x",
        "c++",
        str(SKETCH),
        "-x",
        "c++",
        str(out / "harness.cpp"),
        "-o",
        str(out / "valve_board"),
    ]
    return subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=180)


@pytest.fixture(scope="module")
def firmware(tmp_path_factory) -> Path:
    """The sketch built for this machine (sanitizers when the toolchain has them)."""
    if CXX is None:
        pytest.skip("no host C++ compiler to build the sketch with")
    out = tmp_path_factory.mktemp("valve_board_fw")
    built = _compile(out, sanitize=True)
    if built.returncode != 0 and "sanitize" in built.stderr:
        built = _compile(out, sanitize=False)
    assert built.returncode == 0, built.stderr
    return out / "valve_board"


def run_script(firmware: Path, ops: list[tuple[str, bytes | int]]) -> list[bytes]:
    """The firmware's output after boot and after each op."""
    lines = [f"x {arg.hex()}" if kind == "x" else f"{kind} {arg}" for kind, arg in ops]
    proc = subprocess.run(
        [str(firmware)],
        check=False,
        input=("\n".join(lines) + "\n").encode(),
        capture_output=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr.decode(errors="replace")
    chunks = proc.stdout.split(b"#\n")
    assert chunks[-1] == b""
    return chunks[:-1]


def reference(ops: list[tuple[str, bytes | int]]) -> list[bytes]:
    """What BoardLogic (the emulator's firmware) answers to the same script."""
    board, now_ms = BoardLogic(), 0
    out = [board.boot(0.0)]
    for kind, arg in ops:
        if kind == "x":
            assert isinstance(arg, bytes)
            out.append(b"".join(reply for _, reply in board.feed(arg, now_ms / 1000)))
        else:
            assert isinstance(arg, int)
            now_ms += arg
            out.append(b"")
        board.tick(now_ms / 1000)
    return out


def test_boot_line_and_basic_session_match_the_python_firmware(firmware):
    ops: list[tuple[str, bytes | int]] = [
        ("x", encode_command("W", 1, ["ms=300"])),
        ("x", encode_command("V", 2)),
        ("x", encode_duty(3, {"F1": 35.5, "F2": 0.0})),
        ("x", encode_command("S", 4)),
        ("t", 250),
        ("x", encode_command("H", 5)),
        ("t", 250),
        ("x", encode_command("S", 6)),
        ("t", 350),
        ("x", encode_command("S", 7)),
        ("x", encode_duty(8, {"F1": 1.0})),
        ("x", encode_command("V", 9)),
        ("x", encode_duty(10, {"F2": 100.0})),
    ]
    got = run_script(firmware, ops)
    assert got == reference(ops)
    assert got[0] == b"\r\nREADY softgrip-valve-board 1.0 channels=F1,F2 watchdog_ms=300 *9A\n"
    assert b"wd=tripped" in got[10] and b"ERR 8 tripped" in got[11]


def _mutate(rng: random.Random, line: bytes) -> bytes:
    """One transmission fault (or none) in a command line."""
    body = bytearray(line.rstrip(b"\n"))
    choice = rng.randrange(9)
    pos = rng.randrange(len(body))
    if choice == 0:
        body[pos] ^= 1 << rng.randrange(8)
    elif choice == 1:
        del body[pos]
    elif choice == 2:
        body.insert(pos, rng.choice(b" *=.\r\x00\xff0A"))
    elif choice == 3:
        body = body[:pos]
    elif choice == 4:
        body = body * rng.randint(2, 4)
    elif choice == 5:
        body = bytearray(rng.randbytes(rng.randint(1, 90)))
    return bytes(body) + b"\n"


def _random_command(rng: random.Random, seq: int) -> bytes:
    """A well-formed command, sometimes with arguments the board must refuse."""
    letter = rng.choice("DDDVSHW")
    if letter == "W":
        ms = rng.choice([10, 49, 50, 300, 10000, 10001, 65535])
        return encode_command("W", seq, [f"ms={ms}"])
    if letter != "D":
        return encode_command(letter, seq)
    names = rng.sample(["F1", "F2", "F3", "f1"], rng.randint(1, 3))
    duties = ["0", "0.0", "35.5", "100", "100.0", "100.1", "999.9", "7"]
    values = [rng.choice(duties) for _ in names]
    args = [f"{n}={v}" for n, v in zip(names, values, strict=True)]
    return frame(" ".join([letter, str(seq), *args]))


def test_fuzzed_traffic_gets_the_same_replies_as_the_python_firmware(firmware):
    rng = random.Random(20240531)
    ops: list[tuple[str, bytes | int]] = []
    for i in range(1500):
        if rng.random() < 0.15:
            ops.append(("t", rng.choice([1, 50, 200, 299, 300, 301, 400])))
            continue
        line = _random_command(rng, rng.choice([i, 65535, 0, 99999]) % 65536)
        ops.append(("x", _mutate(rng, line) if rng.random() < 0.5 else line))
    got, want = run_script(firmware, ops), reference(ops)
    assert len(got) == len(want)
    for k, (g, w) in enumerate(zip(got, want, strict=True)):
        assert g == w, f"op {k} {ops[k - 1] if k else 'boot'!r}: sketch {g!r} != python {w!r}"


def test_bytes_split_across_reads_and_overlong_lines(firmware):
    line = encode_duty(4, {"F1": 12.3})
    ops: list[tuple[str, bytes | int]] = [
        ("x", line[:5]),
        ("x", line[5:]),
        ("x", b"V 5 " + b"z" * 300 + b"\n"),
        ("x", b"\r\n\n"),
        ("x", encode_command("S", 6)),
    ]
    got = run_script(firmware, ops)
    assert got == reference(ops)
    assert b"ERR - overflow" in got[3] and b"duty=12.3,0.0" in got[5]


def test_software_pwm_runs_at_40_hz_with_the_commanded_duty(firmware):
    ops: list[tuple[str, bytes | int]] = [
        ("x", encode_command("W", 1, ["ms=5000"])),  # a long window without commands
        ("x", encode_duty(2, {"F1": 35.5, "F2": 80.0})),
        ("p", 1000),
        ("x", encode_duty(3, {"F1": 100.0, "F2": 0.0})),
        ("p", 200),
    ]
    got = run_script(firmware, ops)
    first = dict(item.split("=") for item in got[3].decode().split()[1:])
    pin5, edges5 = first["5"].split("/")
    pin6, edges6 = first["6"].split("/")
    assert float(pin5) == pytest.approx(0.355, abs=0.003)
    assert float(pin6) == pytest.approx(0.80, abs=0.003)
    assert int(edges5) in (39, 40, 41) and int(edges6) in (39, 40, 41)  # 25 ms period
    second = got[5].decode()
    assert " 5=1.0000/" in second and " 6=" not in second  # fully open, fully closed


def test_the_watchdog_closes_the_valve_pins(firmware):
    ops: list[tuple[str, bytes | int]] = [
        ("x", encode_duty(1, {"F1": 50.0})),
        ("p", 290),
        ("p", 100),
        ("p", 100),
    ]
    got = run_script(firmware, ops)
    assert " 5=0.5" in got[2].decode()
    assert got[4] == b"#pwm\n"  # the watchdog tripped during the previous window
