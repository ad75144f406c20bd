// softgrip valve board firmware: PWM solenoid valves behind a checksummed, watchdogged protocol.
//
// For the Soft Robotics Toolkit fluidic control board (an Arduino driving solenoid valves
// through MOSFETs): the PWM duty of a valve sets a finger's inflation pressure. The PC talks to
// it with softgrip-lab's `valves: board` driver; docs/valve-board-protocol.md is the reference
// and softgrip_lab/testing/valveboard/board.py is this sketch's logic in Python (keep in step).
//
//   host -> board   D 17 F1=35.5 F2=0.0 *CB      set duty (0..100 %, one decimal)
//                   V 18 *8F                     vent: every valve to 0 %, re-arm the watchdog
//                   S 19 *C6                     status
//                   H 20 *2B                     heartbeat
//                   W 21 ms=300 *18              watchdog period (50..10000 ms)
//   board -> host   READY softgrip-valve-board 1.0 channels=F1,F2 watchdog_ms=300 *9A
//                   OK 17 *C3
//                   OK 19 duty=35.5,0.0 wd=armed watchdog_ms=300 fw=1.0 channels=F1,F2 *DE
//                   ERR 17 crc *6B   (reasons: crc syntax range channel tripped overflow)
//
// `*CC` is the CRC-8 (poly 0x07, init 0, as SMBus) of everything before " *", two hex digits.
// Watchdog: while any valve is open, no command answered OK for watchdog_ms vents every valve
// and latches "tripped" (D is refused) until the host sends V.
// Wiring: put a pull-down on every MOSFET gate, so a reset (pins float) closes the valves.
// No dynamic allocation; every buffer is fixed and bounds-checked.

#include <Arduino.h>
#if defined(__AVR__)
#include <avr/wdt.h>
#endif

// ---- configuration --------------------------------------------------------------------------

#define FW_VERSION "1.0"
static const uint32_t BAUD = 115200;
static const uint8_t NUM_CHANNELS = 2;
static const char *const CHANNEL_NAMES[NUM_CHANNELS] = {"F1", "F2"};
static const uint8_t VALVE_PINS[NUM_CHANNELS] = {5, 6};
static const uint8_t VALVE_OPEN = HIGH;   // pin level that opens (inflates) a valve
static const uint8_t VALVE_CLOSED = LOW;
static const uint32_t PWM_PERIOD_US = 25000UL;  // 40 Hz: slow enough for solenoid valves
static const uint16_t WATCHDOG_MS_DEFAULT = 300;
static const uint16_t WATCHDOG_MS_MIN = 50;
static const uint16_t WATCHDOG_MS_MAX = 10000;

static_assert(PWM_PERIOD_US % 1000UL == 0, "PWM period must be a whole number of 1000 us");
static_assert(PWM_PERIOD_US >= 11000UL && PWM_PERIOD_US <= 34000UL, "PWM must be ~30..90 Hz");

// ---- protocol limits ------------------------------------------------------------------------

static const uint8_t MAX_LINE = 63;   // bytes of a command line before '\n'
static const uint8_t MAX_ARGS = 16;   // a 63-byte line holds at most 15 "k=v" arguments
static const uint8_t OUT_MAX = 160;   // the status reply of 4 channels, names up to 8 chars
static const uint16_t DUTY_MAX_TENTHS = 1000;

enum WatchdogState : uint8_t { WD_IDLE, WD_ARMED, WD_TRIPPED };
static const char *const WD_NAMES[] = {"idle", "armed", "tripped"};

// ---- state ----------------------------------------------------------------------------------

static uint16_t dutyTenths[NUM_CHANNELS];
static uint8_t pinLevel[NUM_CHANNELS];
static WatchdogState wdState = WD_IDLE;
static uint16_t watchdogMs = WATCHDOG_MS_DEFAULT;
static uint32_t lastFedMs = 0;
static uint32_t pwmStartUs = 0;
static char rxLine[MAX_LINE + 1];
static uint8_t rxLen = 0;
static bool rxOverflow = false;

// ---- output: a bounded line buffer ----------------------------------------------------------

struct Out {
  char buf[OUT_MAX];
  uint8_t len;
};

static void outChar(Out &o, char c) {
  if (o.len < OUT_MAX - 6) {  // always leave room for " *CC\n"
    o.buf[o.len++] = c;
  }
}

static void outStr(Out &o, const char *s) {
  while (*s != '\0') {
    outChar(o, *s++);
  }
}

static void outUint(Out &o, uint32_t v) {
  char digits[10];
  uint8_t n = 0;
  do {
    digits[n++] = (char)('0' + (v % 10));
    v /= 10;
  } while (v != 0 && n < sizeof(digits));
  while (n > 0) {
    outChar(o, digits[--n]);
  }
}

static void outTenths(Out &o, uint16_t tenths) {
  outUint(o, tenths / 10);
  outChar(o, '.');
  outChar(o, (char)('0' + tenths % 10));
}

static uint8_t crc8(const char *data, uint8_t n) {
  uint8_t crc = 0;
  for (uint8_t i = 0; i < n; i++) {
    crc ^= (uint8_t)data[i];
    for (uint8_t bit = 0; bit < 8; bit++) {
      crc = (crc & 0x80) ? (uint8_t)((crc << 1) ^ 0x07) : (uint8_t)(crc << 1);
    }
  }
  return crc;
}

static const char HEX_DIGITS[] = "0123456789ABCDEF";

// Frames the body as "BODY *CC\n" and writes it in one call.
static void sendFramed(Out &o) {
  uint8_t crc = crc8(o.buf, o.len);
  o.buf[o.len++] = ' ';
  o.buf[o.len++] = '*';
  o.buf[o.len++] = HEX_DIGITS[crc >> 4];
  o.buf[o.len++] = HEX_DIGITS[crc & 0x0F];
  o.buf[o.len++] = '\n';
  Serial.write((const uint8_t *)o.buf, o.len);
}

static void sendOk(int32_t seq) {
  Out o = {{0}, 0};
  outStr(o, "OK ");
  outUint(o, (uint32_t)seq);
  sendFramed(o);
}

// seq < 0: the board could not read it ("-")
static void sendErr(int32_t seq, const char *reason) {
  Out o = {{0}, 0};
  outStr(o, "ERR ");
  if (seq < 0) {
    outChar(o, '-');
  } else {
    outUint(o, (uint32_t)seq);
  }
  outChar(o, ' ');
  outStr(o, reason);
  sendFramed(o);
}

static void outChannelNames(Out &o) {
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {
    if (ch > 0) {
      outChar(o, ',');
    }
    outStr(o, CHANNEL_NAMES[ch]);
  }
}

static void sendStatus(int32_t seq) {
  Out o = {{0}, 0};
  outStr(o, "OK ");
  outUint(o, (uint32_t)seq);
  outStr(o, " duty=");
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {
    if (ch > 0) {
      outChar(o, ',');
    }
    outTenths(o, dutyTenths[ch]);
  }
  outStr(o, " wd=");
  outStr(o, WD_NAMES[wdState]);
  outStr(o, " watchdog_ms=");
  outUint(o, watchdogMs);
  outStr(o, " fw=" FW_VERSION " channels=");
  outChannelNames(o);
  sendFramed(o);
}

static void sendReady() {
  Out o = {{0}, 0};
  outStr(o, "READY softgrip-valve-board " FW_VERSION " channels=");
  outChannelNames(o);
  outStr(o, " watchdog_ms=");
  outUint(o, watchdogMs);
  Serial.write((const uint8_t *)"\r\n", 2);  // ends any boot noise, so READY starts a line
  sendFramed(o);
}

// ---- valves ---------------------------------------------------------------------------------

static void writeValve(uint8_t ch, uint8_t level) {
  if (pinLevel[ch] != level) {  // digitalWrite is slow: only on a change
    pinLevel[ch] = level;
    digitalWrite(VALVE_PINS[ch], level);
  }
}

static void ventAll() {
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {
    dutyTenths[ch] = 0;
    writeValve(ch, VALVE_CLOSED);
  }
}

// Software PWM: each valve is open for the first duty fraction of every period.
static void updatePwm(uint32_t nowUs) {
  uint32_t phase = nowUs - pwmStartUs;  // unsigned: survives the 70-minute micros() wrap
  if (phase >= PWM_PERIOD_US) {
    pwmStartUs += PWM_PERIOD_US * (phase / PWM_PERIOD_US);
    phase %= PWM_PERIOD_US;
  }
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {
    uint32_t onUs = (uint32_t)dutyTenths[ch] * (PWM_PERIOD_US / 1000UL);
    writeValve(ch, phase < onUs ? VALVE_OPEN : VALVE_CLOSED);
  }
}

static void runWatchdog(uint32_t nowMs) {
  if (wdState == WD_ARMED && (uint32_t)(nowMs - lastFedMs) > watchdogMs) {
    ventAll();
    wdState = WD_TRIPPED;
  }
}

// ---- parsing --------------------------------------------------------------------------------

struct Token {
  const char *p;
  uint8_t n;
};

static bool isDigit(char c) { return c >= '0' && c <= '9'; }

static int8_t hexValue(char c) {
  if (c >= '0' && c <= '9') return (int8_t)(c - '0');
  if (c >= 'A' && c <= 'F') return (int8_t)(c - 'A' + 10);
  if (c >= 'a' && c <= 'f') return (int8_t)(c - 'a' + 10);
  return -1;
}

// 1..5 digits, at most 65535; -1 otherwise.
static int32_t parseSeq(const char *p, uint8_t n) {
  if (n < 1 || n > 5) return -1;
  int32_t v = 0;
  for (uint8_t i = 0; i < n; i++) {
    if (!isDigit(p[i])) return -1;
    v = v * 10 + (p[i] - '0');
  }
  return v <= 65535 ? v : -1;
}

// "ddd" or "ddd.d" (1..3 digits) as tenths of a percent; -1 when malformed.
static int16_t parseTenths(const char *p, uint8_t n) {
  uint8_t i = 0;
  int16_t whole = 0;
  while (i < n && isDigit(p[i]) && i < 3) {
    whole = (int16_t)(whole * 10 + (p[i] - '0'));
    i++;
  }
  if (i == 0) return -1;
  if (i == n) return (int16_t)(whole * 10);
  if (i + 2 == n && p[i] == '.' && isDigit(p[i + 1])) return (int16_t)(whole * 10 + (p[i + 1] - '0'));
  return -1;
}

static bool tokenIs(const Token &t, const char *s) {
  uint8_t i = 0;
  for (; i < t.n; i++) {
    if (s[i] == '\0' || s[i] != t.p[i]) return false;
  }
  return s[i] == '\0';
}

static bool sameToken(const Token &a, const Token &b) {
  if (a.n != b.n) return false;
  for (uint8_t i = 0; i < a.n; i++) {
    if (a.p[i] != b.p[i]) return false;
  }
  return true;
}

// Splits p[0..n) at every single space (empty tokens included); false if more than `cap`.
static bool splitTokens(const char *p, uint8_t n, Token *tok, uint8_t cap, uint8_t &count) {
  count = 0;
  uint8_t start = 0;
  for (uint8_t i = 0; i <= n; i++) {
    if (i == n || p[i] == ' ') {
      if (count == cap) return false;
      tok[count].p = p + start;
      tok[count].n = (uint8_t)(i - start);
      count++;
      start = (uint8_t)(i + 1);
    }
  }
  return true;
}

// The seq as a host would read it from the raw line (its second space-separated field).
static int32_t rawSeq(const char *line, uint8_t len) {
  uint8_t i = 0;
  while (i < len && line[i] != ' ') i++;
  if (i == len) return -1;
  uint8_t start = ++i;
  while (i < len && line[i] != ' ') i++;
  return parseSeq(line + start, (uint8_t)(i - start));
}

// Checks " *CC" at the end: 1 ok (bodyLen set), 0 bad CRC, -1 not a protocol line.
static int8_t unframe(const char *line, uint8_t len, uint8_t &bodyLen) {
  int16_t star = -1;
  for (int16_t i = (int16_t)len - 2; i >= 0; i--) {
    if (line[i] == ' ' && line[i + 1] == '*') {
      star = i;
      break;
    }
  }
  if (star < 0 || star + 4 != (int16_t)len) return -1;
  int8_t hi = hexValue(line[star + 2]), lo = hexValue(line[star + 3]);
  if (hi < 0 || lo < 0) return -1;
  bodyLen = (uint8_t)star;
  if (crc8(line, bodyLen) != (uint8_t)((hi << 4) | lo)) return 0;
  for (uint8_t i = 0; i < bodyLen; i++) {
    if ((uint8_t)line[i] >= 0x80) return -1;  // not ASCII: noise that matched its CRC
  }
  return 1;
}

// ---- commands -------------------------------------------------------------------------------

static void feedWatchdog() { lastFedMs = millis(); }

static int8_t channelIndex(const Token &name) {
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {
    if (tokenIs(name, CHANNEL_NAMES[ch])) return (int8_t)ch;
  }
  return -1;
}

// Splits "key=value" at the first '='; false when there is none or the key is empty.
static bool splitPair(const Token &arg, Token &key, Token &value) {
  for (uint8_t i = 0; i < arg.n; i++) {
    if (arg.p[i] == '=') {
      key.p = arg.p;
      key.n = i;
      value.p = arg.p + i + 1;
      value.n = (uint8_t)(arg.n - i - 1);
      return i > 0;
    }
  }
  return false;
}

// All or nothing: a refused D leaves every duty as it was.
static void cmdDuty(int32_t seq, const Token *args, uint8_t nargs) {
  Token keys[MAX_ARGS];
  int16_t tenths[MAX_ARGS];
  if (nargs == 0) return sendErr(seq, "syntax");
  for (uint8_t i = 0; i < nargs; i++) {
    Token value;
    if (!splitPair(args[i], keys[i], value)) return sendErr(seq, "syntax");
    tenths[i] = parseTenths(value.p, value.n);
    if (tenths[i] < 0) return sendErr(seq, "syntax");
    for (uint8_t j = 0; j < i; j++) {
      if (sameToken(keys[i], keys[j])) return sendErr(seq, "syntax");
    }
  }
  if (wdState == WD_TRIPPED) return sendErr(seq, "tripped");
  int8_t index[MAX_ARGS];
  for (uint8_t i = 0; i < nargs; i++) {
    index[i] = channelIndex(keys[i]);
    if (index[i] < 0) return sendErr(seq, "channel");
  }
  for (uint8_t i = 0; i < nargs; i++) {
    if (tenths[i] > (int16_t)DUTY_MAX_TENTHS) return sendErr(seq, "range");
  }
  bool anyOpen = false;
  for (uint8_t i = 0; i < nargs; i++) dutyTenths[index[i]] = (uint16_t)tenths[i];
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) anyOpen = anyOpen || dutyTenths[ch] > 0;
  wdState = anyOpen ? WD_ARMED : WD_IDLE;
  feedWatchdog();
  sendOk(seq);
}

static void cmdWatchdog(int32_t seq, const Token *args, uint8_t nargs) {
  Token key, value;
  if (nargs != 1 || !splitPair(args[0], key, value) || !tokenIs(key, "ms")) {
    return sendErr(seq, "syntax");
  }
  int32_t ms = parseSeq(value.p, value.n);  // the same 1..5 digit grammar
  if (ms < 0) {
    bool digits = value.n >= 1 && value.n <= 5;
    for (uint8_t i = 0; i < value.n; i++) digits = digits && isDigit(value.p[i]);
    return sendErr(seq, digits ? "range" : "syntax");  // 65536..99999 is a number, too big
  }
  if (ms < WATCHDOG_MS_MIN || ms > WATCHDOG_MS_MAX) return sendErr(seq, "range");
  watchdogMs = (uint16_t)ms;
  feedWatchdog();
  sendOk(seq);
}

static void handleLine(const char *line, uint8_t len) {
  int32_t seq = rawSeq(line, len);
  uint8_t bodyLen = 0;
  int8_t framed = unframe(line, len, bodyLen);
  if (framed == 0) return sendErr(seq, "crc");
  if (framed < 0) return sendErr(seq, "syntax");
  Token tok[MAX_ARGS + 2];
  uint8_t ntok = 0;
  if (!splitTokens(line, bodyLen, tok, MAX_ARGS + 2, ntok)) return sendErr(seq, "syntax");
  if (ntok < 2 || tok[0].n != 1 || seq < 0) return sendErr(seq, "syntax");
  const Token *args = tok + 2;
  uint8_t nargs = (uint8_t)(ntok - 2);
  switch (tok[0].p[0]) {
    case 'D': return cmdDuty(seq, args, nargs);
    case 'W': return cmdWatchdog(seq, args, nargs);
    case 'V':
    case 'S':
    case 'H':
      break;
    default: return sendErr(seq, "syntax");
  }
  if (nargs != 0) return sendErr(seq, "syntax");
  if (tok[0].p[0] == 'V') {
    ventAll();
    wdState = WD_IDLE;
  }
  feedWatchdog();
  if (tok[0].p[0] == 'S') return sendStatus(seq);
  sendOk(seq);
}

// Assembles lines byte by byte; CR is dropped anywhere, an overlong line is answered at its end.
static void readSerial() {
  while (Serial.available() > 0) {
    int c = Serial.read();
    if (c < 0) return;
    if (c == '\r') continue;
    if (c != '\n') {
      if (rxLen < MAX_LINE) {
        rxLine[rxLen++] = (char)c;
      } else {
        rxOverflow = true;
      }
      continue;
    }
    if (rxOverflow) {
      sendErr(-1, "overflow");
    } else if (rxLen > 0) {  // an empty line lets the host flush noise: no reply
      rxLine[rxLen] = '\0';
      handleLine(rxLine, rxLen);
    }
    rxLen = 0;
    rxOverflow = false;
  }
}

// ---- Arduino entry points -------------------------------------------------------------------

void setup() {
#if defined(__AVR__)
  MCUSR = 0;      // clear the reset cause first, or an old bootloader loops on watchdog resets
  wdt_disable();
#endif
  for (uint8_t ch = 0; ch < NUM_CHANNELS; ch++) {  // valves closed before anything else
    pinMode(VALVE_PINS[ch], OUTPUT);
    pinLevel[ch] = VALVE_OPEN;  // differs from the target, so writeValve really writes
    writeValve(ch, VALVE_CLOSED);
    dutyTenths[ch] = 0;
  }
  Serial.begin(BAUD);
  pwmStartUs = micros();
  lastFedMs = millis();
  sendReady();
#if defined(__AVR__)
  wdt_enable(WDTO_250MS);  // a hung sketch resets the chip, and a reset closes the valves
#endif
}

void loop() {
#if defined(__AVR__)
  wdt_reset();
#endif
  readSerial();
  runWatchdog(millis());
  updatePwm(micros());
}
