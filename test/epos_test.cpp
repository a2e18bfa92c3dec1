// The turntable's EPOS: the DCU's client (dcu/epos.hpp) and the simulated EPOS 70/10 (sim/epos_sim.hpp).
// - Frames and CRCs against worked examples of the documented format, the CRC computed three ways: the
//   client's CalcFieldCRC over words, the simulator's bitwise CRC-16/XMODEM over bytes, and this file's
//   own table-driven CRC-16/XMODEM (checked against the catalogue's check value).
// - The simulator's CiA 402 state machine (with refusals), object dictionary (with error codes), line
//   handshakes and profile position motion.
// - The client end to end against the simulator, over a line carrying 11 bytes per millisecond each way
//   (115200 baud): power-up to operation enabled, a target within the profile's time, halt, values
//   refused, flipped bits, a dead line, a drive fault and its reset.
// - Homing: the simulator's homing mode, and the client's homing against it (both methods, the zero
//   checked against the simulator's true position and the switch's, a homing error, a switch never
//   found, no target while homing, a halt, a fault, a drive that loses its reference).
#include "dcu/epos.hpp"
#include "sim/epos_sim.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace dcu::epos;
using sim::EposParams;
using sim::EposSim;
using Bytes = std::vector<uint8_t>;

namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------------
// a third CRC: CRC-16/XMODEM (width 16, poly 0x1021, init 0, refin false, refout false, xorout 0) by a
// 256-entry table, over bytes

struct XmodemTable {
  uint16_t t[256];
  XmodemTable() {
    for (int i = 0; i < 256; ++i) {
      uint16_t c = uint16_t(i << 8);
      for (int b = 0; b < 8; ++b) c = uint16_t(c & 0x8000 ? (c << 1) ^ 0x1021 : c << 1);
      t[i] = c;
    }
  }
};

uint16_t xmodem(const uint8_t* p, size_t n) {
  static const XmodemTable table;
  uint16_t crc = 0;
  for (size_t i = 0; i < n; ++i) crc = uint16_t((crc << 8) ^ table.t[((crc >> 8) ^ p[i]) & 0xFF]);
  return crc;
}
uint16_t xmodem(const Bytes& b) { return xmodem(b.data(), b.size()); }

// the second way of the brief: XMODEM over the words as big-endian bytes, without the zero CRC word
uint16_t xmodem_words(const std::vector<uint16_t>& w) {
  Bytes be;
  for (uint16_t x : w) be.push_back(uint8_t(x >> 8)), be.push_back(uint8_t(x & 0xFF));
  return xmodem(be);
}

std::string hex(const Bytes& b) {
  std::string s;
  char buf[8];
  for (uint8_t x : b) std::snprintf(buf, sizeof buf, "%02X ", x), s += buf;
  return s;
}

Bytes drain(Client& c) {
  Bytes out(64);
  out.resize(c.transmit(out.data(), out.size()));
  return out;
}
void feed(Client& c, const Bytes& b) { c.receive(b.data(), b.size()); }

Config config() {
  Config c;
  c.counts_per_rad = float(4 * 512 * 100 / (2 * kPi));     // 32594.9: 512 lines, quadrature, gear 100
  c.velocity_rpm_per_rad_s = float(100 * 60 / (2 * kPi));  // 954.93 motor rpm per turntable rad/s
  c.accel_rpm_s_per_rad_s2 = c.velocity_rpm_per_rad_s;
  return c;
}

// the answer frame's bytes on the wire after its OpCode: (Len - 1), the data words and the CRC, low
// bytes first; the CRC by this file's XMODEM
Bytes answer_rest(const std::vector<uint16_t>& data) {
  std::vector<uint16_t> w{uint16_t(data.size() - 1)};
  w.insert(w.end(), data.begin(), data.end());
  const uint16_t crc = xmodem_words(w);
  Bytes b{uint8_t(data.size() - 1)};
  for (uint16_t x : data) b.push_back(uint8_t(x & 0xFF)), b.push_back(uint8_t(x >> 8));
  b.push_back(uint8_t(crc & 0xFF)), b.push_back(uint8_t(crc >> 8));
  return b;
}

}  // namespace

// ===================================================================================================
// the CRC

// The catalogue (Greg Cook's "Catalogue of parametrised CRC algorithms", CRC-16/XMODEM, alias
// CRC-16/ACORN, CRC-16/LTE, CRC-16/V-41-MSB): check = 0x31C3 over the ASCII bytes "123456789".
TEST(EposCrc, CatalogueCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(xmodem(reinterpret_cast<const uint8_t*>(s), 9), 0x31C3);
  EXPECT_EQ(EposSim::crc_xmodem(reinterpret_cast<const uint8_t*>(s), 9), 0x31C3);
}

// The CalcFieldCRC worked example the maxon documentation prints: the EPOS4 Communication Guide
// (CCMC 2019-11, rel8759), section 2.2.9 "Example: Command Instruction" (pp. 2-17 to 2-19), a ReadObject
// of "Home Position" (0x30B0) from node 1 in the EPOS4's framing: DataArray [0x0260, 0xB001, 0x0030,
// 0x0000] gives the CRC 0x622E; the answer [0x0400, 0x0000, 0x0000, 0x9001, 0x0000, CRC] has the CRC
// 0x5C9A, and CalcFieldCRC over a received frame including its CRC is 0 ("valid value for CRC is 0").
// The EPOS4's header word differs from the first-generation EPOS's, but the CRC is the same algorithm.
TEST(EposCrc, TheGuidesWorkedExample) {
  const uint16_t request[4] = {0x0260, 0xB001, 0x0030, 0x0000};
  EXPECT_EQ(frame_crc(request, 4), 0x622E);
  const uint16_t answer[6] = {0x0400, 0x0000, 0x0000, 0x9001, 0x0000, 0x5C9A};
  EXPECT_EQ(frame_crc(answer, 6), 0x5C9A);  // the CRC word is taken as 0 whatever it holds
  EXPECT_EQ(xmodem_words({0x0260, 0xB001, 0x0030}), 0x622E);
  EXPECT_EQ(xmodem_words({0x0400, 0x0000, 0x0000, 0x9001, 0x0000}), 0x5C9A);
  // the whole frame with its CRC leaves no remainder
  EXPECT_EQ(xmodem_words({0x0260, 0xB001, 0x0030, 0x622E}), 0);
  EXPECT_EQ(xmodem_words({0x0400, 0x0000, 0x0000, 0x9001, 0x0000, 0x5C9A}), 0);
}

// The client's CalcFieldCRC over words equals XMODEM over the words as big-endian bytes (without the
// zero word), this file's and the simulator's, on random frames of every length.
TEST(EposCrc, WordsAndBytesAgreeOnRandomFrames) {
  std::mt19937 rng(7);
  for (int k = 0; k < 20000; ++k) {
    const int n = 1 + int(rng() % kMaxData);
    std::vector<uint16_t> w(n + 1);
    for (auto& x : w) x = uint16_t(rng());
    uint16_t frame[kMaxFrameWords + 1];
    for (int i = 0; i <= n; ++i) frame[i] = w[i];
    frame[n + 1] = uint16_t(rng());  // whatever the CRC field holds
    const uint16_t crc = frame_crc(frame, n + 2);
    ASSERT_EQ(crc, xmodem_words(w));
    ASSERT_EQ(crc, EposSim::crc_words(w.data(), w.size()));
  }
}

// ===================================================================================================
// the frames

// ReadObject of the statusword (index 0x6041, subindex 0, node 0). The format: the EPOS Communication
// Guide (first generation), "ReadObject": OpCode 0x10, Len 2, [Index, Node-ID (high byte) | SubIndex];
// libEPOS (ptroja/mrrocpp, src/edp/epos/epos.c, ReadObject) builds the same header word 0x1001. The CRC
// 0xC39A is CRC-16/XMODEM over the bytes 10 01 60 41 00 00 (e.g. Python's binascii.crc_hqx(..., 0)),
// checked here by this file's XMODEM.
TEST(EposFrame, ReadObjectStatusword) {
  const Frame f = read_object(kStatusword, 0, 0);
  ASSERT_EQ(f.words(), 4u);
  EXPECT_EQ(f.opcode(), 0x10);
  EXPECT_EQ(f.word[0], 0x1001);
  EXPECT_EQ(f.word[1], 0x6041);
  EXPECT_EQ(f.word[2], 0x0000);
  EXPECT_EQ(f.word[3], 0xC39A);
  EXPECT_EQ(xmodem_words({0x1001, 0x6041, 0x0000}), 0xC39A);
  uint8_t b[32];
  ASSERT_EQ(wire_bytes(f, b, sizeof b), 8u);
  EXPECT_EQ(hex(Bytes(b, b + 8)), "10 01 41 60 00 00 9A C3 ");

  // the client's own first request, on the wire with its handshake: OpCode, wait for 'O', the rest
  Client c;
  ASSERT_TRUE(c.init(config()));
  c.tick();
  EXPECT_EQ(hex(drain(c)), "10 ");
  EXPECT_EQ(drain(c).size(), 0u);  // nothing more before the EPOS's ready 'O'
  feed(c, {kAckOk});
  EXPECT_EQ(hex(drain(c)), "01 41 60 00 00 9A C3 ");
  EXPECT_EQ(c.counters().frames_sent, 1u);
}

// WriteObject of the controlword, 0x000F (enable operation). The Guide's "WriteObject": OpCode 0x11,
// Len 4, [Index, Node-ID | SubIndex, data low word, data high word]; libEPOS's header word 0x1103.
// CRC 0xAAF2 = XMODEM over 11 03 60 40 00 00 00 0F 00 00.
TEST(EposFrame, WriteObjectControlword) {
  const Frame f = write_object(kControlword, 0, 0x000F);
  ASSERT_EQ(f.words(), 6u);
  const uint16_t want[6] = {0x1103, 0x6040, 0x0000, 0x000F, 0x0000, 0xAAF2};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.word[i], want[i]) << i;
  EXPECT_EQ(xmodem_words({0x1103, 0x6040, 0x0000, 0x000F, 0x0000}), 0xAAF2);
  uint8_t b[32];
  ASSERT_EQ(wire_bytes(f, b, sizeof b), 12u);
  EXPECT_EQ(hex(Bytes(b, b + 12)), "11 03 40 60 00 00 0F 00 00 00 F2 AA ");
}

// WriteObject of the target position 100000 = 0x000186A0 (an INTEGER32: low word 0x86A0 first, as
// libEPOS's moveAbsolute splits it). CRC 0x7B1C = XMODEM over 11 03 60 7A 00 00 86 A0 00 01.
TEST(EposFrame, WriteObjectTargetPosition) {
  const Frame f = write_object(kTargetPosition, 0, 100000);
  const uint16_t want[6] = {0x1103, 0x607A, 0x0000, 0x86A0, 0x0001, 0x7B1C};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(f.word[i], want[i]) << i;
  EXPECT_EQ(xmodem_words({0x1103, 0x607A, 0x0000, 0x86A0, 0x0001}), 0x7B1C);
  uint8_t b[32];
  ASSERT_EQ(wire_bytes(f, b, sizeof b), 12u);
  EXPECT_EQ(hex(Bytes(b, b + 12)), "11 03 7A 60 00 00 A0 86 01 00 1C 7B ");
  // a negative target: two's complement, -100000 = 0xFFFE7960
  const Frame g = write_object(kTargetPosition, 0, uint32_t(int32_t(-100000)));
  EXPECT_EQ(g.word[3], 0x7960);
  EXPECT_EQ(g.word[4], 0xFFFE);
  EXPECT_EQ(g.crc(), xmodem_words({0x1103, 0x607A, 0x0000, 0x7960, 0xFFFE}));
  // a node ID goes in the high byte of the subindex word
  EXPECT_EQ(read_object(kStatusword, 0, 1).word[2], 0x0100);
}

// An answer frame: the EPOS's answer to the ReadObject of the statusword, no error, statusword 0x0737
// (operation enabled, voltage enabled, quick stop off, offset current measured, remote, target reached).
// The Guide's answer: OpCode 0x00, Len 4, [error code low, high, data low, high]; libEPOS's readAnswer
// takes the error code from words 1 and 2 and the data from 3 and 4. Header 0x0003; CRC 0x3C5C = XMODEM
// over 00 03 00 00 00 00 07 37 00 00. The client as the receiver: 'O' to the OpCode, 'O' after the CRC
// (then at once the next request's OpCode), 'F' for a bad CRC.
TEST(EposFrame, AnswerFrame) {
  EXPECT_EQ(xmodem_words({0x0003, 0x0000, 0x0000, 0x0737, 0x0000}), 0x3C5C);
  const uint16_t w[6] = {0x0003, 0x0000, 0x0000, 0x0737, 0x0000, 0};
  EXPECT_EQ(frame_crc(w, 6), 0x3C5C);
  const Bytes rest = answer_rest({0x0000, 0x0000, 0x0737, 0x0000});
  EXPECT_EQ(hex(rest), "03 00 00 00 00 37 07 00 00 5C 3C ");
  // an answer to a WriteObject: Len 2, the error code only; CRC 0xAA51 over 00 01 00 00 00 00
  EXPECT_EQ(hex(answer_rest({0x0000, 0x0000})), "01 00 00 00 00 51 AA ");

  Client c;
  ASSERT_TRUE(c.init(config()));
  c.tick();
  drain(c);
  feed(c, {kAckOk});
  drain(c);
  feed(c, {kAckOk});          // end ack: the EPOS took the request
  EXPECT_EQ(drain(c).size(), 0u);
  feed(c, {kOpAnswer});       // the answer's OpCode ...
  EXPECT_EQ(hex(drain(c)), "4F ");  // ... is acknowledged
  feed(c, rest);
  // 'O': CRC good; then the next request at once: operation enabled but the mode not yet checked, so
  // the WriteObject of 0x6060 = 1
  EXPECT_EQ(hex(drain(c)), "4F 11 ");
  EXPECT_EQ(c.statusword(), 0x0737);
  EXPECT_EQ(c.state(), State::operation_enabled);
  EXPECT_FALSE(c.ready());  // not before profile position mode is checked
  EXPECT_EQ(c.counters().answers, 1u);

  // the mode's WriteObject: 11 | 'O' | 03 60 60 00 00 01 00 00 00 CRC
  feed(c, {kAckOk});
  const Bytes wr = drain(c);
  const uint16_t crc = xmodem_words({0x1103, 0x6060, 0x0000, 0x0001, 0x0000});
  EXPECT_EQ(wr, Bytes({0x03, 0x60, 0x60, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, uint8_t(crc & 0xFF), uint8_t(crc >> 8)}));
  // 'F' after the CRC: sent again once the line has been quiet for a tick
  feed(c, {kAckFail});
  EXPECT_EQ(drain(c).size(), 0u);
  c.tick();
  EXPECT_EQ(hex(drain(c)), "11 ");
  EXPECT_EQ(c.counters().f_answers, 1u);
  EXPECT_EQ(c.counters().retries, 1u);
  EXPECT_EQ(c.counters().frames_sent, 3u);
  // this time its answer arrives with a flipped bit: the client answers 'F' and sends the request again
  feed(c, {kAckOk});
  drain(c);
  feed(c, {kAckOk, kOpAnswer});
  EXPECT_EQ(hex(drain(c)), "4F ");
  Bytes bad = answer_rest({0x0000, 0x0000});
  bad[2] ^= 0x20;
  feed(c, bad);
  EXPECT_EQ(hex(drain(c)), "46 ");
  EXPECT_EQ(c.counters().crc_errors, 1u);
  c.tick();
  EXPECT_EQ(hex(drain(c)), "11 ");
  EXPECT_FALSE(c.fault());
}

// An answer of the wrong length for its request (a read answered with the error code alone, CRC good):
// not this request's answer, so nothing of it is taken, and the request goes again.
TEST(EposFrame, AnAnswerOfTheWrongLengthIsNotTaken) {  // SAFETY(epos-answer-length)
  Client c;
  ASSERT_TRUE(c.init(config()));
  c.tick();
  EXPECT_EQ(hex(drain(c)), "10 ");  // the statusword's ReadObject
  feed(c, {kAckOk});
  drain(c);
  feed(c, {kAckOk, kOpAnswer});
  EXPECT_EQ(hex(drain(c)), "4F ");
  feed(c, answer_rest({0x0000, 0x0000}));  // a write's answer: no data words
  drain(c);
  EXPECT_EQ(c.counters().bad_answers, 1u);
  EXPECT_EQ(c.counters().answers, 0u);
  EXPECT_EQ(c.state(), State::unknown);  // no statusword taken
  c.tick();
  EXPECT_EQ(hex(drain(c)), "10 ");  // asked again
  EXPECT_EQ(c.counters().retries, 1u);
}

// The simulator on the wire: the client's statusword ReadObject byte for byte, its answer parsed here.
TEST(EposFrame, TheSimulatorAnswersTheReadObject) {
  EposSim s;
  s.step(0.2);  // past the initialisation: switch on disabled (0x0140 with offset current measured)
  ASSERT_EQ(s.state(), EposSim::State::switch_on_disabled);
  s.receive(Bytes{0x10});
  EXPECT_EQ(hex(s.transmit()), "4F ");
  s.receive(Bytes{0x01, 0x41, 0x60, 0x00, 0x00, 0x9A, 0xC3});
  EXPECT_EQ(hex(s.transmit()), "4F 00 ");  // end ack, the answer's OpCode
  EXPECT_EQ(s.transmit().size(), 0u);     // the rest only after the master's 'O'
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.transmit(), answer_rest({0x0000, 0x0000, 0x0140, 0x0000}));
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.counters().frames, 1u);
  EXPECT_EQ(s.counters().answers_refused, 0u);

  // the controlword's WriteObject from write_object(): 0x0006 (shutdown), answered with error 0
  uint8_t b[32];
  const size_t n = wire_bytes(write_object(kControlword, 0, kCmdShutdown), b, sizeof b);
  s.receive(b, 1);
  EXPECT_EQ(hex(s.transmit()), "4F ");
  s.receive(b + 1, n - 1);
  EXPECT_EQ(hex(s.transmit()), "4F 00 ");
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.transmit(), answer_rest({0x0000, 0x0000}));
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.state(), EposSim::State::ready_to_switch_on);
}

TEST(EposFrame, TheSimulatorRefusesBadFrames) {
  EposSim s;
  s.step(0.2);
  // an unknown OpCode: 'F' at once
  s.receive(Bytes{0x12});
  EXPECT_EQ(hex(s.transmit()), "46 ");
  EXPECT_EQ(s.counters().unknown_opcodes, 1u);
  // a bad CRC: 'F' after it, and nothing applied
  uint8_t b[32];
  const size_t n = wire_bytes(write_object(kControlword, 0, kCmdShutdown), b, sizeof b);
  b[n - 1] ^= 0x01;
  s.receive(b, n);
  EXPECT_EQ(hex(s.transmit()), "4F 46 ");
  EXPECT_EQ(s.counters().crc_errors, 1u);
  EXPECT_EQ(s.state(), EposSim::State::switch_on_disabled);
  // a ReadObject of Len 4: taken (CRC good) but answered with maxon's "RS232 command illegal"
  const uint16_t d[4] = {kStatusword, 0, 0, 0};
  Frame f;
  ASSERT_TRUE(make_frame(kOpRead, d, 4, f));
  const size_t m = wire_bytes(f, b, sizeof b);
  s.receive(b, m);
  EXPECT_EQ(hex(s.transmit()), "4F 4F 00 ");
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.transmit(), answer_rest({0xFFBF, 0x0F00, 0x0000, 0x0000}));
  s.receive(Bytes{kAckOk});
  // an object that does not exist, over the wire: 0x06020000 in the answer's error words
  const size_t k = wire_bytes(read_object(0x1234, 0), b, sizeof b);
  s.receive(b, k);
  s.transmit();
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.transmit(), answer_rest({0x0000, 0x0602, 0x0000, 0x0000}));
  s.receive(Bytes{kAckOk});
  // another node: maxon's "error in Node-ID"
  const size_t j = wire_bytes(read_object(kStatusword, 0, 5), b, sizeof b);
  s.receive(b, j);
  s.transmit();
  s.receive(Bytes{kAckOk});
  EXPECT_EQ(s.transmit(), answer_rest({0xFFB9, 0x0F00, 0x0000, 0x0000}));
  s.receive(Bytes{kAckOk});
  // a frame left incomplete is dropped after the frame timeout; the next one is taken
  s.receive(Bytes{0x10, 0x01, 0x41});
  s.transmit();
  s.step(0.6);
  EXPECT_EQ(s.counters().frame_timeouts, 1u);
  const size_t r = wire_bytes(read_object(kStatusword, 0), b, sizeof b);
  s.receive(b, r);
  EXPECT_EQ(hex(s.transmit()), "4F 4F 00 ");
}

// ===================================================================================================
// the simulator's object dictionary and state machine

TEST(EposSim, ObjectDictionaryErrorCodes) {
  EposSim s;
  uint32_t v = 0;
  EXPECT_EQ(s.read_object(0x1234, 0, v), kErrNoObject);
  EXPECT_EQ(s.write_object(0x1234, 0, 1), kErrNoObject);
  EXPECT_EQ(s.read_object(kStatusword, 1, v), kErrSubindex);
  for (uint16_t ro : {kStatusword, kModesDisplay, kPositionActual, kErrorRegister, kErrorCode}) {
    EXPECT_EQ(s.write_object(ro, 0, 0), kErrReadOnly) << std::hex << ro;
  }
  EXPECT_EQ(s.write_object(kProfileVelocity, 0, 0), kErrRange);
  EXPECT_EQ(s.write_object(kProfileVelocity, 0, 25001), kErrRange);  // above 0x607F
  EXPECT_EQ(s.write_object(kProfileVelocity, 0, 25000), kErrNone);
  EXPECT_EQ(s.write_object(kProfileAcceleration, 0, 0), kErrRange);
  EXPECT_EQ(s.write_object(kModes, 0, 7), kErrRange);
  EXPECT_EQ(s.write_object(kModes, 0, 0x101), kErrRange);
  EXPECT_EQ(s.write_object(kControlword, 0, 0x10000), kErrRange);
  EXPECT_EQ(s.write_object(kModes, 0, 1), kErrNone);
  EXPECT_EQ(s.read_object(kModesDisplay, 0, v), kErrNone);
  EXPECT_EQ(v, 1u);
  EXPECT_EQ(s.write_object(kModes, 0, uint32_t(-1)), kErrNone);  // position mode, -1
  EXPECT_EQ(s.read_object(kModesDisplay, 0, v), kErrNone);
  EXPECT_EQ(v, 0xFFu);
  EXPECT_EQ(s.write_object(kTargetPosition, 0, uint32_t(-5)), kErrNone);
  EXPECT_EQ(s.read_object(kTargetPosition, 0, v), kErrNone);
  EXPECT_EQ(int32_t(v), -5);
}

TEST(EposSim, StateMachineTransitionsAndRefusals) {
  using S = EposSim::State;
  EposSim s;
  const auto cw = [&](uint16_t w) { return s.write_object(kControlword, 0, w); };
  // power-up: not ready to switch on, then by itself switch on disabled
  EXPECT_EQ(s.state(), S::not_ready);
  EXPECT_EQ(decode(s.statusword()), State::not_ready);
  cw(kCmdShutdown);  // refused while initialising
  EXPECT_EQ(s.state(), S::not_ready);
  s.step(0.2);
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  EXPECT_EQ(s.statusword() & 0x4F, 0x40);
  const uint32_t r0 = s.counters().refused_transitions;
  EXPECT_EQ(r0, 1u);
  // enable operation and switch on from switch on disabled: refused, the state stays
  EXPECT_EQ(cw(kCmdEnableOperation), kErrNone);  // the write itself is taken
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  cw(kCmdSwitchOn);
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  EXPECT_EQ(s.counters().refused_transitions, r0 + 2);
  // the sequence
  cw(kCmdShutdown);
  EXPECT_EQ(s.state(), S::ready_to_switch_on);
  EXPECT_EQ(decode(s.statusword()), State::ready_to_switch_on);
  cw(kCmdSwitchOn);
  EXPECT_EQ(s.state(), S::switched_on);
  EXPECT_EQ(decode(s.statusword()), State::switched_on);
  cw(kCmdEnableOperation);
  EXPECT_EQ(s.state(), S::operation_enabled);
  EXPECT_EQ(decode(s.statusword()), State::operation_enabled);
  EXPECT_TRUE(s.statusword() & kSwVoltageEnabled);
  cw(kCmdDisableOperation);
  EXPECT_EQ(s.state(), S::switched_on);
  cw(kCmdEnableOperation);
  cw(kCmdShutdown);
  EXPECT_EQ(s.state(), S::ready_to_switch_on);
  cw(kCmdEnableOperation);  // CiA 402's switch on + enable operation: 3 then 4
  EXPECT_EQ(s.state(), S::operation_enabled);
  cw(kCmdDisableVoltage);
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  // quick stop from operation enabled: quick stop active, then by itself switch on disabled
  cw(kCmdShutdown), cw(kCmdSwitchOn), cw(kCmdEnableOperation);
  cw(kCmdQuickStop);
  EXPECT_EQ(s.state(), S::quick_stop_active);
  EXPECT_EQ(decode(s.statusword()), State::quick_stop_active);
  const uint32_t r1 = s.counters().refused_transitions;
  cw(kCmdEnableOperation);  // no way back from quick stop active (its option: to switch on disabled)
  EXPECT_EQ(s.state(), S::quick_stop_active);
  EXPECT_EQ(s.counters().refused_transitions, r1 + 1);
  s.step(0.01);
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  // a fault: fault reaction active, then fault; no command but the reset leaves it
  cw(kCmdShutdown), cw(kCmdSwitchOn), cw(kCmdEnableOperation);
  s.inject_fault(0x8611);
  EXPECT_EQ(s.state(), S::fault_reaction_active);
  EXPECT_EQ(decode(s.statusword()), State::fault_reaction_active);
  s.step(0.01);
  EXPECT_EQ(s.state(), S::fault);
  EXPECT_EQ(decode(s.statusword()), State::fault);
  EXPECT_TRUE(s.statusword() & kSwFault);
  EXPECT_TRUE(s.statusword() & kSwFollowingError);
  uint32_t v = 0;
  s.read_object(kErrorCode, 0, v);
  EXPECT_EQ(v, 0x8611u);
  s.read_object(kErrorRegister, 0, v);
  EXPECT_EQ(v, 0x81u);
  const uint32_t r2 = s.counters().refused_transitions;
  cw(kCmdShutdown), cw(kCmdEnableOperation);
  EXPECT_EQ(s.state(), S::fault);
  EXPECT_EQ(s.counters().refused_transitions, r2 + 2);
  cw(kCmdFaultReset);  // bit 7's rising edge
  EXPECT_EQ(s.state(), S::switch_on_disabled);
  s.read_object(kErrorCode, 0, v);
  EXPECT_EQ(v, 0u);
  EXPECT_FALSE(s.statusword() & kSwFollowingError);
  // a reset needs the edge: bit 7 held high from before resets nothing
  s.inject_fault(0x8611);
  s.step(0.01);
  EXPECT_EQ(s.state(), S::fault);
  cw(kCmdFaultReset);
  EXPECT_EQ(s.state(), S::fault);
  cw(0x0000), cw(kCmdFaultReset);
  EXPECT_EQ(s.state(), S::switch_on_disabled);
}

namespace {

// a simulator brought to operation enabled in profile position mode, with a profile, directly
EposSim enabled(uint32_t v_rpm, uint32_t a_rpm_s) {
  EposSim s;
  s.step(0.2);
  s.write_object(kModes, 0, 1);
  s.write_object(kProfileVelocity, 0, v_rpm);
  s.write_object(kProfileAcceleration, 0, a_rpm_s);
  s.write_object(kProfileDeceleration, 0, a_rpm_s);
  s.write_object(kControlword, 0, kCmdShutdown);
  s.write_object(kControlword, 0, kCmdSwitchOn);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  return s;
}

// the trapezoid's (or triangle's) duration for distance d at v_max and a [units/s, units/s^2]
double profile_time(double d, double v, double a) {
  return d >= v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
}

}  // namespace

TEST(EposSim, ProfilePositionMoveIsTrapezoidal) {
  const uint32_t v_rpm = 477, a_rpm_s = 955;
  EposSim s = enabled(v_rpm, a_rpm_s);
  ASSERT_EQ(s.state(), EposSim::State::operation_enabled);
  const double k = 2048.0 / 60;  // counts/s per rpm
  EXPECT_TRUE(s.statusword() & kSwTargetReached);  // standing, no set-point
  // the handshake: target, bit 4 up (absolute, at once), the acknowledgement, bit 4 down
  s.write_object(kTargetPosition, 0, 32595);
  s.write_object(kControlword, 0, kCmdSetpoint);
  EXPECT_TRUE(s.statusword() & kSwSetpointAck);
  EXPECT_FALSE(s.statusword() & kSwTargetReached);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  EXPECT_FALSE(s.statusword() & kSwSetpointAck);
  double t = 0, vmax = 0;
  while (!(s.statusword() & kSwTargetReached) && t < 10) {
    s.step(0.001);
    t += 0.001;
    vmax = std::max(vmax, std::abs(s.velocity()));
    ASSERT_LE(s.position(), 32595 + 1e-9);  // no overshoot
  }
  EXPECT_NEAR(t, profile_time(32595, v_rpm * k, a_rpm_s * k), 0.003);
  EXPECT_LE(vmax, v_rpm * k * (1 + 1e-12));
  EXPECT_GT(vmax, v_rpm * k * 0.999);
  EXPECT_EQ(s.position(), 32595);
  EXPECT_EQ(s.velocity(), 0);
  // a short move: a triangle, below the profile velocity
  s.write_object(kTargetPosition, 0, 32595 - 2000);
  s.write_object(kControlword, 0, kCmdSetpoint);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  t = 0, vmax = 0;
  while (!(s.statusword() & kSwTargetReached) && t < 10) {
    s.step(0.001);
    t += 0.001;
    vmax = std::max(vmax, std::abs(s.velocity()));
  }
  EXPECT_NEAR(t, profile_time(2000, v_rpm * k, a_rpm_s * k), 0.003);
  EXPECT_LT(vmax, v_rpm * k);
  EXPECT_EQ(s.position(), 32595 - 2000);
  // relative (bit 6): from the set-point; not at once (bit 5 clear) behind a motion: buffered
  s.write_object(kTargetPosition, 0, 1000);
  s.write_object(kControlword, 0, kCmdEnableOperation | kCwNewSetpoint | kCwChangeImmediately | kCwRelative);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  s.step(0.05);
  s.write_object(kTargetPosition, 0, 40000);
  s.write_object(kControlword, 0, kCmdEnableOperation | kCwNewSetpoint);
  EXPECT_EQ(s.target(), 32595 - 1000);  // still the first
  s.write_object(kControlword, 0, kCmdEnableOperation);
  for (int i = 0; i < 5000 && !(s.statusword() & kSwTargetReached); ++i) s.step(0.001);
  EXPECT_EQ(s.position(), 40000);
  EXPECT_EQ(s.counters().setpoints, 4u);
}

TEST(EposSim, HaltStopsOnTheDecelerationAndResumes) {
  EposSim s = enabled(477, 955);
  const double k = 2048.0 / 60, v = 477 * k, a = 955 * k;
  s.write_object(kTargetPosition, 0, 100000);
  s.write_object(kControlword, 0, kCmdSetpoint);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  s.step(1.0);  // cruising
  ASSERT_NEAR(s.velocity(), v, 1e-6);
  const double at = s.position();
  s.write_object(kControlword, 0, kCmdEnableOperation | kCwHalt);
  double t = 0;
  while (s.velocity() != 0 && t < 5) s.step(0.001), t += 0.001;
  EXPECT_NEAR(t, v / a, 0.002);
  EXPECT_NEAR(s.position() - at, v * v / (2 * a), 2);
  EXPECT_TRUE(s.statusword() & kSwTargetReached);  // halted: "reached" is the standstill
  EXPECT_EQ(s.target(), 100000);
  // the halt released: on to the target
  s.write_object(kControlword, 0, kCmdEnableOperation);
  EXPECT_FALSE(s.statusword() & kSwTargetReached);
  for (int i = 0; i < 10000 && !(s.statusword() & kSwTargetReached); ++i) s.step(0.001);
  EXPECT_EQ(s.position(), 100000);
}

TEST(EposSim, AFaultWhileMovingStopsOnTheQuickStopRamp) {
  EposSim s = enabled(477, 955);
  s.write_object(kQuickStopDeceleration, 0, 10000);
  s.write_object(kTargetPosition, 0, 100000);
  s.write_object(kControlword, 0, kCmdSetpoint);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  s.step(1.0);
  s.inject_fault(0x8611);
  EXPECT_EQ(s.state(), EposSim::State::fault_reaction_active);
  s.step(0.1);  // 477 rpm at 10000 rpm/s: 48 ms
  EXPECT_EQ(s.state(), EposSim::State::fault);
  EXPECT_EQ(s.velocity(), 0);
  const double at = s.position();
  s.step(1.0);
  EXPECT_EQ(s.position(), at);
  EXPECT_LT(at, 100000);
}

// ===================================================================================================
// the client against the simulator

namespace {

// the DCU and the EPOS on one line: 11 bytes per millisecond each way (115200 baud), bit flips aimed at a
// frame's body or OpCode, a dead line
struct Bench {
  Client dcu;
  EposSim epos;
  double t = 0;
  // the DCU's wishes
  float target = 0, velocity = 0.5f, acceleration = 1.0f;
  bool halt = true;
  // the line
  bool dead = false;
  int flip_body = 0;    // flip a bit in the first body byte of the next this many frames the EPOS receives
  int flip_opcode = 0;  // ... in the next this many OpCode bytes it receives
  int flip_answer = 0;  // ... in the 6th byte of the next this many answers' rests (a data or CRC byte)
  int body_byte = 0, answer_byte = 0;
  std::vector<EposSim::State> states;

  Bytes sent;  // every byte the EPOS received
  explicit Bench(const EposParams& p = {}, const Config& c = config()) : epos(p) {
    EXPECT_TRUE(dcu.init(c));
    states.push_back(epos.state());
  }
  void down(uint8_t b) {
    if (dead) return;
    body_byte = epos.line() == EposSim::Line::body ? body_byte + 1 : 0;
    if (flip_body > 0 && body_byte == 1) b ^= 0x08, --flip_body;
    if (flip_opcode > 0 && epos.line() == EposSim::Line::opcode) b ^= 0x04, --flip_opcode;
    sent.push_back(b);
    epos.receive(&b, 1);
  }
  void up(uint8_t b) {
    if (epos.line() == EposSim::Line::end_ack) {
      if (++answer_byte == 6 && flip_answer > 0) b ^= 0x10, --flip_answer;
    } else {
      answer_byte = 0;
    }
    if (dead) return;
    dcu.receive(&b, 1);
  }
  void pump() {
    int budget_down = 11, budget_up = 11;
    for (bool moved = true; moved;) {
      moved = false;
      uint8_t b;
      while (budget_down > 0 && dcu.transmit(&b, 1) == 1) --budget_down, moved = true, down(b);
      while (budget_up > 0 && epos.transmit(&b, 1) == 1) --budget_up, moved = true, up(b);
    }
  }
  void tick() {
    dcu.command(target, velocity, acceleration, halt);
    dcu.tick();
    pump();
    epos.step(0.001);
    t += 0.001;
    if (epos.state() != states.back()) states.push_back(epos.state());
  }
  template <class F>
  bool run_until(F done, double seconds) {
    const double end = t + seconds;
    while (t < end) {
      tick();
      if (done()) return true;
    }
    return false;
  }
  void run(double seconds) {
    const double end = t + seconds;
    while (t < end) tick();
  }
  bool up_and_ready() { return run_until([&] { return dcu.ready(); }, 1.0); }
  double counts(float rad) const { return double(rad) * config().counts_per_rad; }
};

}  // namespace

TEST(EposClient, RefusesABadConfiguration) {
  Client c;
  Config bad = config();
  bad.counts_per_rad = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(c.init(bad));
  bad = config();
  bad.velocity_rpm_per_rad_s = -1;
  EXPECT_FALSE(c.init(bad));
  bad = config();
  bad.timeout_ticks = 0;
  EXPECT_FALSE(c.init(bad));
  bad = config();
  bad.accel_rpm_s_per_rad_s2 = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(c.init(bad));
  // refused: silent, and a fault
  c.command(1, 1, 1, false);
  c.tick();
  EXPECT_EQ(drain(c).size(), 0u);
  EXPECT_TRUE(c.fault());
  EXPECT_FALSE(c.ready());
}

TEST(EposClient, FromPowerUpToOperationEnabled) {
  using S = EposSim::State;
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  EXPECT_LT(b.t, 0.2);  // 0.1 s of the drive's own initialisation, then a few frames
  EXPECT_EQ(b.states, (std::vector<S>{S::not_ready, S::switch_on_disabled, S::ready_to_switch_on, S::switched_on,
                                      S::operation_enabled}));
  EXPECT_EQ(b.epos.mode(), 1);
  EXPECT_EQ(b.dcu.state(), State::operation_enabled);
  EXPECT_FALSE(b.dcu.fault());
  EXPECT_TRUE(b.dcu.halted());  // the DCU asks to stand: enabled, halted
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  b.run(0.5);
  EXPECT_TRUE(b.dcu.ready());
  EXPECT_EQ(b.epos.position(), 0);
  const Counters& n = b.dcu.counters();
  EXPECT_EQ(n.crc_errors + n.f_answers + n.timeouts + n.retries + n.failures + n.bad_answers + n.sdo_errors, 0u);
  EXPECT_LE(n.frames_sent - n.answers, 1u);  // every request answered, but one under way
  EXPECT_EQ(b.epos.counters().refused_transitions, 0u);
  EXPECT_GT(n.answers, 50u);  // polling: the statusword and the position every 10 ticks
}

TEST(EposClient, ATargetIsReachedWithinTheProfilesTime) {
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 1.0f, b.velocity = 0.5f, b.acceleration = 1.0f, b.halt = false;
  const double t0 = b.t;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  const double took = b.t - t0;
  // the profile as the drive holds it (rpm and rpm/s, rounded by the client) and the trapezoid's time
  EXPECT_EQ(b.epos.profile_velocity(), 477u);      // 0.5 rad/s * 954.93
  EXPECT_EQ(b.epos.profile_acceleration(), 955u);  // 1.0 rad/s^2 * 954.93
  EXPECT_EQ(b.epos.profile_deceleration(), 955u);
  const double k = config().counts_per_rad;
  const double v = 477 / 954.9297 * k, a = 955 / 954.9297 * k;
  const double T = profile_time(b.counts(1.0f), v, a);  // 2.50 s
  EXPECT_NEAR(T, 2.5, 0.01);
  EXPECT_GE(took, T);         // the drive follows the profile ...
  EXPECT_LE(took, T + 0.04);  // ... and the handshake and the polling add a few ms
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(1.0f)), 0.5);
  EXPECT_NEAR(b.dcu.angle(), 1.0f, 1e-4f);
  EXPECT_EQ(b.dcu.target_counts(), std::lround(b.counts(1.0f)));
  EXPECT_EQ(b.dcu.counters().setpoints, 1u);
  // it stays reached; a change within the deadband sends nothing new
  b.target = 1.0f + 2.0f / config().counts_per_rad;
  b.run(0.2);
  EXPECT_TRUE(b.dcu.target_reached());
  EXPECT_EQ(b.dcu.counters().setpoints, 1u);
  // back, and a new target while moving (change at once)
  b.target = -0.5f;
  b.run(0.5);
  b.target = 0.25f;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(0.25f)), 0.5);
  EXPECT_EQ(b.dcu.counters().setpoints, 3u);
  EXPECT_EQ(b.dcu.counters().timeouts + b.dcu.counters().retries, 0u);
}

TEST(EposClient, HaltStandsAndReleaseGoesOn) {  // SAFETY(epos-halt)
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 2.0f, b.halt = false;
  b.run(1.5);  // cruising at 0.5 rad/s
  const double at = b.epos.position();
  ASSERT_GT(at, b.counts(0.4f));
  b.halt = true;
  b.run(1.5);
  const double k = config().counts_per_rad;
  const double v = 477 / 954.9297 * k, a = 955 / 954.9297 * k;
  EXPECT_EQ(b.epos.velocity(), 0);
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  // stopped on the profile's deceleration (plus what it ran in the few ms the halt took to arrive)
  EXPECT_NEAR(b.epos.position() - at, v * v / (2 * a), 0.02 * v);
  EXPECT_LT(b.epos.position(), b.counts(2.0f));
  EXPECT_FALSE(b.dcu.target_reached());
  EXPECT_TRUE(b.dcu.ready());
  const double stood = b.epos.position();
  b.run(0.5);
  EXPECT_EQ(b.epos.position(), stood);
  // released: on to the target
  b.halt = false;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(2.0f)), 0.5);
}

TEST(EposClient, ANonFiniteValueIsNeverSentAndTheDriveStands) {  // SAFETY(epos-values)
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 0.5f, b.halt = false;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  const double at = b.epos.position();
  uint32_t sent = 0;
  b.epos.read_object(kTargetPosition, 0, sent);
  // a NaN target: refused; the drive does not move, and is halted
  b.target = nan;
  b.run(1.0);
  EXPECT_EQ(b.epos.position(), at);
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  EXPECT_FALSE(b.dcu.target_reached());
  EXPECT_GE(b.dcu.counters().refused_commands, 1000u);
  uint32_t now = 0;
  b.epos.read_object(kTargetPosition, 0, now);
  EXPECT_EQ(now, sent);
  EXPECT_FALSE(b.dcu.fault());  // a refused command is not a fault of the drive
  // while moving: a bad velocity or acceleration halts it
  b.target = 2.0f;
  b.run(1.0);
  ASSERT_GT(std::abs(b.epos.velocity()), 0);
  for (float bad_v : {nan, inf, -inf, 0.0f, -0.5f, 1e30f}) {
    b.velocity = bad_v;
    b.run(1.0);
    EXPECT_EQ(b.epos.velocity(), 0) << bad_v;
    EXPECT_TRUE(b.epos.controlword() & kCwHalt);
    b.velocity = 0.5f;
    b.run(0.3);
  }
  b.acceleration = nan;
  b.run(1.0);
  EXPECT_EQ(b.epos.velocity(), 0);
  b.acceleration = 1.0f;
  b.target = 1e10f;  // past int32 counts
  b.run(1.0);
  EXPECT_EQ(b.epos.velocity(), 0);
  // what the drive holds was never touched by a bad value
  EXPECT_EQ(b.epos.profile_velocity(), 477u);
  EXPECT_EQ(b.epos.profile_acceleration(), 955u);
  // valid again: on to the target
  b.target = 2.0f;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(2.0f)), 0.5);
}

TEST(EposClient, AFlippedBitIsRefusedAndTheRequestSentAgain) {  // SAFETY(epos-crc)
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 1.0f, b.halt = false;
  b.run(0.2);
  // a bit flipped in a byte the DCU sends: the EPOS's CRC fails, it answers 'F', the client retries
  b.flip_body = 1;
  b.run(0.1);
  EXPECT_EQ(b.flip_body, 0);
  EXPECT_EQ(b.epos.counters().crc_errors, 1u);
  EXPECT_EQ(b.dcu.counters().f_answers, 1u);
  EXPECT_EQ(b.dcu.counters().retries, 1u);
  EXPECT_FALSE(b.dcu.fault());
  // a bit flipped in an OpCode: 'F' to an unknown OpCode at once
  b.flip_opcode = 1;
  b.run(0.1);
  EXPECT_EQ(b.epos.counters().unknown_opcodes, 1u);
  EXPECT_EQ(b.dcu.counters().f_answers, 2u);
  EXPECT_EQ(b.dcu.counters().retries, 2u);
  // a bit flipped in an answer: the client's CRC fails, it answers 'F' and asks again
  b.flip_answer = 1;
  b.run(0.1);
  EXPECT_EQ(b.flip_answer, 0);
  EXPECT_EQ(b.dcu.counters().crc_errors, 1u);
  EXPECT_EQ(b.epos.counters().answers_refused, 1u);
  EXPECT_EQ(b.dcu.counters().retries, 3u);
  EXPECT_FALSE(b.dcu.fault());
  EXPECT_TRUE(b.dcu.ready());
  // the move goes on to its target
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(1.0f)), 0.5);
  EXPECT_EQ(b.dcu.counters().failures + b.dcu.counters().timeouts, 0u);
}

TEST(EposClient, ALineThatKeepsCorruptingIsAFaultAfterThreeRetries) {  // SAFETY(epos-retries)
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.flip_body = 4;  // the request and its three retries
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 1.0));
  EXPECT_TRUE(b.dcu.link_fault());
  EXPECT_EQ(b.dcu.counters().f_answers, 4u);
  EXPECT_EQ(b.dcu.counters().retries, 3u);
  EXPECT_EQ(b.dcu.counters().failures, 1u);
  EXPECT_FALSE(b.dcu.ready());
  // latched, though the line is good again
  b.run(0.5);
  EXPECT_TRUE(b.dcu.fault());
  b.dcu.reset_fault();
  ASSERT_TRUE(b.up_and_ready());
  b.target = 0.3f, b.halt = false;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
}

TEST(EposClient, ADeadLineIsAFaultByTimeoutAndTheDriveIsHaltedWhenItComesBack) {  // SAFETY(epos-timeout) SAFETY(epos-fault-halt)
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 3.0f, b.halt = false;
  b.run(1.0);
  ASSERT_GT(std::abs(b.epos.velocity()), 0);
  b.dead = true;
  const double t0 = b.t;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 1.0));
  // the request outstanding, or the next poll's, gets no answer within timeout_ticks
  EXPECT_LE(b.t - t0, (config().timeout_ticks + config().poll_ticks + 5) * 0.001);
  EXPECT_TRUE(b.dcu.link_fault());
  EXPECT_GE(b.dcu.counters().timeouts, 1u);
  EXPECT_FALSE(b.dcu.ready());
  EXPECT_FALSE(b.dcu.target_reached());
  b.run(1.0);
  EXPECT_GE(b.dcu.counters().timeouts, 10u);  // still asking, every timeout
  // the line back: the fault stays latched, and the client halts the drive
  b.dead = false;
  ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() == 0; }, 2.0));
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  EXPECT_LT(b.epos.position(), b.counts(3.0f) - 1000);
  EXPECT_TRUE(b.dcu.fault());
  // the DCU's CLEAR: enabled again and on to the target
  b.dcu.reset_fault();
  ASSERT_TRUE(b.up_and_ready());
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(3.0f)), 0.5);
}

TEST(EposClient, ADriveFaultWhileMovingIsReportedAndResetBringsItBack) {
  using S = EposSim::State;
  Bench b;
  ASSERT_TRUE(b.up_and_ready());
  b.target = 2.0f, b.halt = false;
  b.run(1.0);
  b.epos.inject_fault(0x8611);  // following error
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.05));
  EXPECT_FALSE(b.dcu.ready());
  EXPECT_FALSE(b.dcu.link_fault());
  b.run(0.5);
  EXPECT_EQ(b.epos.state(), S::fault);
  EXPECT_EQ(b.dcu.state(), State::fault);
  EXPECT_TRUE(b.dcu.statusword() & kSwFollowingError);
  EXPECT_TRUE(b.dcu.fault());  // no reset without the DCU's asking
  const double stood = b.epos.position();
  EXPECT_LT(stood, b.counts(2.0f));
  // the reset: fault -> switch on disabled -> ... -> operation enabled, and a new target is reached
  b.states.assign(1, b.epos.state());
  b.dcu.reset_fault();
  ASSERT_TRUE(b.up_and_ready());
  EXPECT_EQ(b.states, (std::vector<S>{S::fault, S::switch_on_disabled, S::ready_to_switch_on, S::switched_on,
                                      S::operation_enabled}));
  EXPECT_FALSE(b.dcu.statusword() & kSwFollowingError);
  b.target = 0.5f;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_NEAR(b.epos.position(), std::lround(b.counts(0.5f)), 0.5);
  EXPECT_EQ(b.dcu.counters().timeouts + b.dcu.counters().failures, 0u);
}

TEST(EposClient, TakesTheDriveInWhateverStateItFindsIt) {
  using S = EposSim::State;
  {  // already enabled by someone else, in another mode, moving: the client sets its mode and stands
    Bench b;
    b.epos.step(0.2);
    b.epos.write_object(kModes, 0, 1);
    b.epos.write_object(kControlword, 0, kCmdShutdown);
    b.epos.write_object(kControlword, 0, kCmdSwitchOn);
    b.epos.write_object(kControlword, 0, kCmdEnableOperation);
    b.epos.write_object(kTargetPosition, 0, 200000);
    b.epos.write_object(kControlword, 0, kCmdSetpoint);
    b.epos.write_object(kModes, 0, 3);
    b.epos.write_object(kModes, 0, 1);
    b.epos.step(0.5);
    ASSERT_GT(std::abs(b.epos.velocity()), 0);
    ASSERT_TRUE(b.up_and_ready());
    b.run(1.0);
    EXPECT_EQ(b.epos.velocity(), 0);  // the DCU asks to stand
    EXPECT_EQ(b.epos.state(), S::operation_enabled);
    b.target = 1.0f, b.halt = false;
    ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
    EXPECT_NEAR(b.epos.position(), std::lround(b.counts(1.0f)), 0.5);
  }
  {  // in fault at start: reported; the reset brings it up
    Bench b;
    b.epos.step(0.2);
    b.epos.inject_fault(0x5113);
    b.run(0.3);
    EXPECT_TRUE(b.dcu.fault());
    EXPECT_FALSE(b.dcu.ready());
    b.dcu.reset_fault();
    ASSERT_TRUE(b.up_and_ready());
  }
  {  // ready to switch on (someone sent shutdown)
    Bench b;
    b.epos.step(0.2);
    b.epos.write_object(kControlword, 0, kCmdShutdown);
    ASSERT_TRUE(b.up_and_ready());
    EXPECT_EQ(b.epos.counters().refused_transitions, 0u);
  }
}

TEST(EposClient, ADriveThatRefusesAValueIsAFault) {  // SAFETY(epos-refusal)
  EposParams p;
  p.max_profile_velocity = 400;  // below what the DCU asks: 0x6081 = 477 out of range
  Bench b(p);
  ASSERT_TRUE(b.up_and_ready());
  b.target = 1.0f, b.halt = false;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.5));
  EXPECT_TRUE(b.dcu.value_fault());
  EXPECT_EQ(b.dcu.last_error(), kErrRange);
  EXPECT_EQ(b.dcu.counters().sdo_errors, 1u);
  b.run(0.5);
  EXPECT_EQ(b.epos.position(), 0);  // never moved
  // a velocity the drive takes, and the reset
  b.velocity = 0.4f;
  b.dcu.reset_fault();
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_EQ(b.epos.profile_velocity(), 382u);
}

// Another master (or the drive's own enable logic) keeps knocking the drive back to switch on disabled:
// the client's commands then arrive in a state that does not allow them (refused by the drive) or find
// it unchanged afterwards; it waits a poll period and asks again, and gets there once it is let.
TEST(EposClient, ADriveThatDoesNotFollowIsAskedAgain) {
  Bench b;
  b.epos.step(0.2);
  for (int i = 0; i < 300; ++i) {
    b.epos.write_object(kControlword, 0, kCmdDisableVoltage);
    b.tick();
  }
  EXPECT_FALSE(b.dcu.ready());
  EXPECT_GE(b.dcu.counters().unchanged, 10u);  // 0.3 s: about one try every poll period (10 ms + frames)
  EXPECT_FALSE(b.dcu.fault());  // not a fault: the drive is simply not there yet
  // no faster than that: each try a command, a statusword, the polls' statusword and position
  EXPECT_LT(b.dcu.counters().frames_sent, 150u);
  ASSERT_TRUE(b.up_and_ready());
  b.target = 0.2f, b.halt = false;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
}

// ===================================================================================================
// homing

namespace {

// the turntable's counts per radian by hand: 512 lines, quadrature, gear 100 (the client's own factor
// is float(this))
constexpr double kCountsPerRad = 4 * 512 * 100 / (2 * kPi);  // 32594.93
constexpr double kCountsPerSecPerRpm = 2048.0 / 60;          // the simulator's motor: counts/s per rpm

// the request the switch tests use, and its values in the drive's units by hand: 0.2 rad/s * 954.93 =
// 190.99 -> 191 rpm; 0.02 rad/s -> 19.10 -> 19 rpm; 1 rad/s^2 -> 955 rpm/s; 0.1 rad * 32594.93 =
// 3259.49 -> 3259 counts
Homing switch_homing(HomingMethod m) {
  Homing h;
  h.method = m;
  h.switch_speed = 0.2f;
  h.zero_speed = 0.02f;
  h.acceleration = 1.0f;
  h.home_offset = 0.1f;
  h.timeout_ticks = 20000;  // 20 s
  return h;
}
constexpr uint32_t kSwitchRpm = 191, kZeroRpm = 19, kHomingRpmS = 955;
constexpr int32_t kOffsetCounts = 3259;

// the WriteObjects among the bytes the EPOS received (its frames and, between them, the DCU's
// acknowledgements of the answers, 'O' or 'F'): index, subindex, value
struct Written {
  uint16_t index;
  uint8_t sub;
  uint32_t value;
};
std::vector<Written> writes_in(const Bytes& b) {
  std::vector<Written> w;
  size_t i = 0;
  while (i < b.size()) {
    const uint8_t op = b[i];
    if (op != kOpRead && op != kOpWrite) {  // an acknowledgement
      ++i;
      continue;
    }
    if (i + 1 >= b.size()) break;
    const size_t len = size_t(b[i + 1]) + 1, n = 2 + 2 * (len + 1);
    if (i + n > b.size()) break;
    const auto word = [&](size_t k) { return uint16_t(b[i + 2 * k] | (b[i + 2 * k + 1] << 8)); };  // data word k
    if (op == kOpWrite && len == 4) w.push_back({word(1), uint8_t(word(2) & 0xFF), word(3) | (uint32_t(word(4)) << 16)});
    i += n;
  }
  return w;
}

// the simulator with its switch ahead of the motor: the motor's true position at power-up -30000, its
// count then 777777 more (an arbitrary zero), the switch at 0 (method 23, ahead on the positive side) or
// at -60000 (method 27); 30000 counts of search either way (4.6 s at 191 rpm)
EposParams switch_ahead(HomingMethod m) {
  EposParams p;
  p.position = -30000;
  p.power_up_offset = 777777;
  p.home_switch = m == HomingMethod::home_switch_positive ? 0 : -60000;
  return p;
}

bool ended(const Client& c) { return c.homing_state() != HomingState::homing; }

}  // namespace

// The frames of the homing objects, checked against this file's XMODEM (the CRC) and the Guide's
// WriteObject layout: 0x6098 (an INTEGER8) = 23, 0x6099 sub 1 = 191 rpm (the subindex in the low byte of
// the second word), 0x607C = -3259 (two's complement), the controlword 0x001F (enable operation and
// bit 4, the homing's start).
TEST(EposFrame, HomingObjects) {
  const Frame m = write_object(kHomingMethod, 0, 23);
  const uint16_t wm[6] = {0x1103, 0x6098, 0x0000, 0x0017, 0x0000, xmodem_words({0x1103, 0x6098, 0x0000, 0x0017, 0x0000})};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(m.word[i], wm[i]) << i;
  const Frame v = write_object(kHomingSpeeds, kSubSwitchSearch, 191);
  EXPECT_EQ(v.word[2], 0x0001);
  EXPECT_EQ(v.word[3], 0x00BF);
  EXPECT_EQ(v.crc(), xmodem_words({0x1103, 0x6099, 0x0001, 0x00BF, 0x0000}));
  uint8_t b[32];
  ASSERT_EQ(wire_bytes(v, b, sizeof b), 12u);
  EXPECT_EQ(hex(Bytes(b, b + 10)), "11 03 99 60 01 00 BF 00 00 00 ");
  const Frame o = write_object(kHomeOffset, 0, uint32_t(int32_t(-3259)));  // 0xFFFFF345
  EXPECT_EQ(o.word[3], 0xF345);
  EXPECT_EQ(o.word[4], 0xFFFF);
  EXPECT_EQ(o.crc(), xmodem_words({0x1103, 0x607C, 0x0000, 0xF345, 0xFFFF}));
  EXPECT_EQ(kCmdHomingStart, 0x001F);
  EXPECT_EQ(write_object(kControlword, 0, kCmdHomingStart).crc(), xmodem_words({0x1103, 0x6040, 0x0000, 0x001F, 0x0000}));
  EXPECT_STREQ(homing_state_name(HomingState::timed_out), "homing timed out");
  EXPECT_STREQ(homing_state_name(HomingState::error), "homing error");
}

TEST(EposSim, HomingObjects) {
  EposSim s;
  uint32_t v = 0;
  EXPECT_EQ(s.read_object(kHomingSpeeds, 0, v), kErrNone);
  EXPECT_EQ(v, 2u);  // two speeds
  EXPECT_EQ(s.write_object(kHomingSpeeds, 0, 2), kErrReadOnly);
  EXPECT_EQ(s.write_object(kHomingSpeeds, 3, 100), kErrSubindex);
  EXPECT_EQ(s.write_object(kHomingSpeeds, kSubSwitchSearch, 0), kErrRange);
  EXPECT_EQ(s.write_object(kHomingSpeeds, kSubSwitchSearch, 25001), kErrRange);  // above 0x607F
  EXPECT_EQ(s.write_object(kHomingSpeeds, kSubSwitchSearch, 191), kErrNone);
  EXPECT_EQ(s.write_object(kHomingSpeeds, kSubZeroSearch, 19), kErrNone);
  EXPECT_EQ(s.read_object(kHomingSpeeds, kSubSwitchSearch, v), kErrNone);
  EXPECT_EQ(v, 191u);
  EXPECT_EQ(s.read_object(kHomingSpeeds, kSubZeroSearch, v), kErrNone);
  EXPECT_EQ(v, 19u);
  EXPECT_EQ(s.write_object(kHomingAcceleration, 0, 0), kErrRange);
  EXPECT_EQ(s.write_object(kHomingAcceleration, 1, 955), kErrSubindex);
  EXPECT_EQ(s.write_object(kHomingAcceleration, 0, 955), kErrNone);
  EXPECT_EQ(s.write_object(kHomeOffset, 0, uint32_t(int32_t(-3259))), kErrNone);
  EXPECT_EQ(s.read_object(kHomeOffset, 0, v), kErrNone);
  EXPECT_EQ(int32_t(v), -3259);
  for (int m : {23, 27, 35}) EXPECT_EQ(s.write_object(kHomingMethod, 0, uint32_t(m)), kErrNone) << m;
  for (int m : {37, 7, 0, -1, 34}) EXPECT_EQ(s.write_object(kHomingMethod, 0, uint32_t(m)), kErrRange) << m;
  EXPECT_EQ(s.write_object(kHomingMethod, 0, 0x123), kErrRange);  // not an INTEGER8
  EXPECT_EQ(s.read_object(kHomingMethod, 0, v), kErrNone);
  EXPECT_EQ(v, 35u);
  EXPECT_EQ(s.write_object(kModes, 0, uint32_t(kHomingMode)), kErrNone);
  EXPECT_EQ(s.read_object(kModesDisplay, 0, v), kErrNone);
  EXPECT_EQ(v, 6u);
}

// The simulator's homing on its own: the search at the switch speed, back at the zero speed, the zero
// latched at the switch (the count there is the home offset), the statusword's bits in each phase, an
// interruption by bit 4, a homing error by a travel limit.
TEST(EposSim, HomingOnTheSwitch) {
  EposParams p;
  p.position = 1000, p.power_up_offset = -424242, p.home_switch = 9000;
  EposSim s(p);
  s.step(0.2);
  ASSERT_EQ(s.position(), 1000 - 424242);
  ASSERT_EQ(s.true_position(), 1000);
  s.write_object(kModes, 0, uint32_t(kHomingMode));
  s.write_object(kHomingMethod, 0, 23);
  s.write_object(kHomingSpeeds, 1, kSwitchRpm);
  s.write_object(kHomingSpeeds, 2, kZeroRpm);
  s.write_object(kHomingAcceleration, 0, kHomingRpmS);
  s.write_object(kHomeOffset, 0, uint32_t(kOffsetCounts));
  s.write_object(kControlword, 0, kCmdShutdown);
  s.write_object(kControlword, 0, kCmdSwitchOn);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  // standing, not started: CiA 402's "homing interrupted or not started" (10 set, 12 and 13 clear)
  EXPECT_EQ(s.statusword() & 0x3400, 0x0400);
  s.write_object(kControlword, 0, kCmdHomingStart);
  EXPECT_EQ(s.counters().homings, 1u);
  s.step(0.001);
  EXPECT_EQ(s.statusword() & 0x3400, 0x0000);  // in progress
  double vmax = 0, vmin = 0;
  for (int i = 0; i < 5000 && !(s.statusword() & kSwHomingAttained); ++i) {
    s.step(0.001);
    vmax = std::max(vmax, s.velocity()), vmin = std::min(vmin, s.velocity());
  }
  ASSERT_TRUE(s.statusword() & kSwHomingAttained);
  EXPECT_NEAR(vmax, kSwitchRpm * kCountsPerSecPerRpm, 1e-9);   // the search: positive, at the switch speed
  EXPECT_NEAR(-vmin, kZeroRpm * kCountsPerSecPerRpm, 1e-9);    // back through the switch at the zero speed
  // the zero: the count at the switch is the home offset, wherever the count stood before
  EXPECT_NEAR(s.position() - s.true_position(), kOffsetCounts - 9000, 1e-6);
  EXPECT_TRUE(s.referenced());
  EXPECT_TRUE(s.statusword() & kSwReferenced);
  for (int i = 0; i < 1000 && s.velocity() != 0; ++i) s.step(0.001);
  EXPECT_EQ(s.statusword() & 0x3400, 0x1400);  // attained and standing
  // past the switch by no more than the zero speed's stopping distance (v^2 / 2a)
  const double v2 = kZeroRpm * kCountsPerSecPerRpm, a = kHomingRpmS * kCountsPerSecPerRpm;
  EXPECT_LT(s.true_position(), 9000);
  EXPECT_GT(s.true_position(), 9000 - v2 * v2 / (2 * a) - 1);
  // the reference stays in profile position mode
  s.write_object(kModes, 0, uint32_t(kProfilePosition));
  EXPECT_TRUE(s.statusword() & kSwReferenced);

  // again, interrupted by bit 4 low: not attained, no error, the reference gone with the new start
  s.write_object(kModes, 0, uint32_t(kHomingMode));
  s.write_object(kHomingMethod, 0, 27);
  s.write_object(kControlword, 0, kCmdEnableOperation);
  s.write_object(kControlword, 0, kCmdHomingStart);
  EXPECT_FALSE(s.referenced());
  s.step(0.3);
  EXPECT_TRUE(s.homing());
  EXPECT_LT(s.velocity(), 0);  // method 27: negative
  s.write_object(kControlword, 0, kCmdEnableOperation);
  EXPECT_FALSE(s.homing());
  s.step(0.5);
  EXPECT_EQ(s.velocity(), 0);
  EXPECT_EQ(s.statusword() & 0x3400, 0x0400);

  // a travel limit before the switch: a homing error (13), and it stops
  EposParams q = p;
  q.travel_max = 5000;
  EposSim l(q);
  l.step(0.2);
  l.write_object(kModes, 0, uint32_t(kHomingMode));
  l.write_object(kHomingMethod, 0, 23);
  l.write_object(kControlword, 0, kCmdShutdown);
  l.write_object(kControlword, 0, kCmdEnableOperation);
  l.write_object(kControlword, 0, kCmdHomingStart);
  for (int i = 0; i < 60000 && !(l.statusword() & kSwHomingError); ++i) l.step(0.001);
  ASSERT_TRUE(l.statusword() & kSwHomingError);
  EXPECT_GE(l.true_position(), 5000);
  EXPECT_FALSE(l.statusword() & kSwHomingAttained);
  for (int i = 0; i < 2000 && l.velocity() != 0; ++i) l.step(0.001);
  EXPECT_EQ(l.statusword() & 0x3400, 0x2400);  // error, standing
  EXPECT_EQ(l.position() - l.true_position(), -424242);  // the zero never moved
}

// Both switch methods through the client: homed, with the zero where the switch is (the count at the
// switch is the home offset, in the simulator's true frame: independent of the client's arithmetic), the
// frames in the order the procedure says, and then a profile-position move that lands where the new
// zero puts it.
TEST(EposClient, HomingOnTheSwitchSetsTheZeroThereAndMovesFollowIt) {
  for (const HomingMethod m : {HomingMethod::home_switch_positive, HomingMethod::home_switch_negative}) {
    SCOPED_TRACE(int(m));
    const EposParams p = switch_ahead(m);
    Bench b(p);
    ASSERT_TRUE(b.up_and_ready());
    EXPECT_EQ(b.dcu.homing_state(), HomingState::not_homed);
    EXPECT_FALSE(b.epos.statusword() & kSwReferenced);
    ASSERT_TRUE(b.dcu.home(switch_homing(m)));
    EXPECT_EQ(b.dcu.homing_state(), HomingState::homing);
    EXPECT_FALSE(b.dcu.home(switch_homing(m)));  // one at a time
    b.halt = false;  // the DCU lets the turntable move (the target is 0 rad: not sent while homing)
    const uint32_t writes0 = b.epos.counters().target_writes;
    double vmax = 0;
    ASSERT_TRUE(b.run_until([&] {
      vmax = std::max(vmax, std::abs(b.epos.velocity()));
      return ended(b.dcu);
    }, 10.0));
    // the angle the client read at the standstill that ended the homing (the DCU's target, 0 rad in the
    // new frame, follows at once): the turntable's true angle from the switch, plus 0.1 rad
    EXPECT_EQ(b.epos.velocity(), 0);
    EXPECT_NEAR(b.dcu.angle(), (b.epos.true_position() - p.home_switch + kOffsetCounts) / kCountsPerRad, 1 / kCountsPerRad);
    ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);
    EXPECT_TRUE(b.dcu.homed());
    EXPECT_EQ(b.epos.counters().target_writes, writes0);
    EXPECT_EQ(b.epos.counters().homings, 1u);
    EXPECT_EQ(b.dcu.counters().homings, 1u);
    EXPECT_EQ(b.epos.mode(), kProfilePosition);  // back in profile position mode
    EXPECT_TRUE(b.epos.referenced());
    EXPECT_NEAR(vmax, kSwitchRpm * kCountsPerSecPerRpm, 1e-9);
    // what the client wrote: the drive holds it
    EXPECT_EQ(b.epos.homing_method(), int8_t(m));
    EXPECT_EQ(b.epos.homing_speed(1), kSwitchRpm);
    EXPECT_EQ(b.epos.homing_speed(2), kZeroRpm);
    EXPECT_EQ(b.epos.homing_acceleration(), kHomingRpmS);
    EXPECT_EQ(b.epos.home_offset(), kOffsetCounts);
    // the zero: the count at the switch is the offset
    EXPECT_NEAR(b.epos.position() - b.epos.true_position(), kOffsetCounts - p.home_switch, 1e-6);
    EXPECT_TRUE(b.dcu.ready());

    // the frames, in order, from the homing method's write: the objects, the mode, the start, the halt,
    // the mode back; no target among them
    const std::vector<Written> w = writes_in(b.sent);
    size_t i = 0;
    while (i < w.size() && w[i].index != kHomingMethod) ++i;
    const std::vector<std::array<uint32_t, 3>> want = {
        {kHomingMethod, 0, uint32_t(m)},      {kHomingSpeeds, 1, kSwitchRpm},    {kHomingSpeeds, 2, kZeroRpm},
        {kHomingAcceleration, 0, kHomingRpmS}, {kHomeOffset, 0, uint32_t(kOffsetCounts)}, {kModes, 0, 6},
        {kControlword, 0, kCmdHomingStart},   {kControlword, 0, kCmdEnableOperation | kCwHalt}, {kModes, 0, 1}};
    ASSERT_LE(i + want.size(), w.size());
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(w[i + k].index, want[k][0]) << k;
      EXPECT_EQ(w[i + k].sub, want[k][1]) << k;
      EXPECT_EQ(w[i + k].value, want[k][2]) << k;
    }

    // a move after homing: to 0.5 rad, which is 0.4 rad past the switch in the true frame
    b.target = 0.5f;
    ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
    const double target_counts = std::lround(0.5 * kCountsPerRad);  // 16297
    EXPECT_NEAR(b.epos.true_position(), p.home_switch + target_counts - kOffsetCounts, 1e-6);
    EXPECT_NEAR(b.dcu.angle(), 0.5f, 1 / kCountsPerRad);
    EXPECT_TRUE(b.dcu.homed());
  }
}

// Homing on the current position (method 35): no motion; the count where it stands becomes the offset.
TEST(EposClient, HomingOnTheCurrentPosition) {
  EposParams p;
  p.position = 12345, p.power_up_offset = -987654;
  Bench b(p);
  ASSERT_TRUE(b.up_and_ready());
  EXPECT_NEAR(b.dcu.angle(), (12345 - 987654) / kCountsPerRad, 1 / kCountsPerRad);  // an arbitrary zero
  Homing h = switch_homing(HomingMethod::actual_position);
  h.home_offset = 0.25f;  // 0.25 * 32594.93 = 8148.73 -> 8149 counts
  b.halt = false;
  ASSERT_TRUE(b.dcu.home(h));
  double vmax = 0;
  const double t0 = b.t;
  ASSERT_TRUE(b.run_until([&] {
    vmax = std::max(vmax, std::abs(b.epos.velocity()));
    return ended(b.dcu);
  }, 1.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);
  EXPECT_LT(b.t - t0, 0.05);  // a handful of frames and a poll
  EXPECT_EQ(vmax, 0);
  EXPECT_EQ(b.epos.true_position(), 12345);
  EXPECT_EQ(b.epos.position(), 8149);
  EXPECT_EQ(b.epos.homing_method(), 35);
  EXPECT_NEAR(b.dcu.angle(), 0.25f, 1 / kCountsPerRad);
  // the DCU's target, 0 rad: the new zero, 8149 counts back in the true frame
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
  EXPECT_EQ(b.epos.true_position(), 12345 - 8149);
  EXPECT_EQ(b.epos.position(), 0);
}

// A homing error: the switch is behind the motor (method 23 searches the positive side) and a travel
// limit comes first. Reported as error, long before the time-out; the drive halted, back in profile
// position mode, unreferenced, its zero where it was. Then an error injected during a search.
TEST(EposClient, AHomingErrorIsReportedAsError) {  // SAFETY(epos-homing-error)
  EposParams p;
  p.position = 0, p.power_up_offset = 5555, p.home_switch = -20000, p.travel_max = 8000;
  Config needs = config();
  needs.require_homing = true;  // (without, the DCU's target would follow at once)
  Bench b(p, needs);
  ASSERT_TRUE(b.up_and_ready());
  b.halt = false;
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  const double t0 = b.t;
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 10.0));
  EXPECT_EQ(b.dcu.homing_state(), HomingState::error);
  EXPECT_FALSE(b.dcu.homed());
  // 8000 counts at 6519 counts/s (1.23 s, and 0.2 s to speed up): reported within a poll of the limit
  EXPECT_LT(b.t - t0, 1.23 + 0.2 + 0.05);
  EXPECT_GT(b.t - t0, 1.23);
  EXPECT_FALSE(b.dcu.fault());  // a homing error is not a fault of the drive
  b.run(0.5);
  EXPECT_EQ(b.epos.velocity(), 0);
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  EXPECT_FALSE(b.epos.referenced());
  EXPECT_EQ(b.epos.position() - b.epos.true_position(), 5555);
  EXPECT_TRUE(b.dcu.ready());

  // again, with the way clear, and an error the drive reports during the search
  Bench c(switch_ahead(HomingMethod::home_switch_positive), needs);
  ASSERT_TRUE(c.up_and_ready());
  c.halt = false;
  ASSERT_TRUE(c.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  ASSERT_TRUE(c.run_until([&] { return c.epos.homing(); }, 1.0));
  c.run(0.5);
  c.epos.inject_homing_error();
  ASSERT_TRUE(c.run_until([&] { return ended(c.dcu); }, 0.1));
  EXPECT_EQ(c.dcu.homing_state(), HomingState::error);
  c.run(0.5);
  EXPECT_EQ(c.epos.velocity(), 0);
  EXPECT_EQ(c.epos.mode(), kProfilePosition);
}

// A switch that is never found (absent): the drive searches on; the client reports timed_out on the
// time-out's tick exactly (not one before), halts the drive and takes it back to profile position mode.
TEST(EposClient, ASwitchNeverFoundTimesOut) {  // SAFETY(epos-homing-timeout)
  EposParams p = switch_ahead(HomingMethod::home_switch_negative);
  p.home_switch_present = false;
  Config needs = config();
  needs.require_homing = true;  // (without, the DCU's target would follow at once)
  Bench b(p, needs);
  ASSERT_TRUE(b.up_and_ready());
  b.halt = false;
  Homing h = switch_homing(HomingMethod::home_switch_negative);
  h.timeout_ticks = 3000;  // 3 s
  ASSERT_TRUE(b.dcu.home(h));
  for (uint32_t k = 1; k < h.timeout_ticks; ++k) {
    b.tick();
    ASSERT_EQ(b.dcu.homing_state(), HomingState::homing) << k;
  }
  EXPECT_TRUE(b.epos.homing());  // still searching
  EXPECT_NEAR(b.epos.velocity(), -(kSwitchRpm * kCountsPerSecPerRpm), 1e-9);
  b.tick();  // the time-out's tick
  EXPECT_EQ(b.dcu.homing_state(), HomingState::timed_out);
  EXPECT_STREQ(homing_state_name(b.dcu.homing_state()), "homing timed out");
  // halted: on the homing deceleration (6519 counts/s at 32595 counts/s^2: 0.2 s), plus a few frames
  ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() == 0; }, 0.3));
  b.run(0.2);
  EXPECT_FALSE(b.epos.homing());
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  EXPECT_TRUE(b.epos.controlword() & kCwHalt);
  EXPECT_FALSE(b.epos.referenced());
  EXPECT_FALSE(b.dcu.homed());
  EXPECT_FALSE(b.dcu.fault());
  EXPECT_TRUE(b.dcu.ready());
}

// No target goes to the drive from the request to the return to profile position mode, however the
// DCU's target changes; a homing asked for while the turntable moves starts from a standstill (the
// drive halted first on its profile's deceleration, the mode changed only at rest).
TEST(EposClient, NoTargetIsSentWhileHoming) {  // SAFETY(epos-homing-no-target) SAFETY(epos-homing-standstill)
  const EposParams p = switch_ahead(HomingMethod::home_switch_positive);
  Bench b(p);
  ASSERT_TRUE(b.up_and_ready());
  b.target = -1.0f, b.halt = false;
  b.run(1.0);  // cruising towards -1 rad
  ASSERT_LT(b.epos.velocity(), -1000);
  const uint32_t writes0 = b.epos.counters().target_writes, setpoints0 = b.epos.counters().setpoints;
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  bool mode_seen = false;
  double v_at_mode = -1;
  int k = 0;
  ASSERT_TRUE(b.run_until([&] {
    if (++k % 50 == 0) b.target = float(k % 7) * 0.3f - 1.0f;  // the DCU's target keeps changing
    if (!mode_seen && b.epos.mode() == kHomingMode) mode_seen = true, v_at_mode = b.epos.velocity();
    EXPECT_EQ(b.epos.counters().target_writes, writes0);
    return ended(b.dcu);
  }, 15.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);
  EXPECT_TRUE(mode_seen);
  EXPECT_EQ(v_at_mode, 0);
  EXPECT_EQ(b.epos.counters().target_writes, writes0);
  EXPECT_EQ(b.epos.counters().setpoints, setpoints0);
  // the zero where the switch is, though the homing began on the move
  EXPECT_NEAR(b.epos.position() - b.epos.true_position(), kOffsetCounts - p.home_switch, 1e-6);
  // then the DCU's target, in the new frame
  b.target = 0.3f;
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  EXPECT_NEAR(b.epos.true_position(), p.home_switch + std::lround(0.3 * kCountsPerRad) - kOffsetCounts, 1e-6);
}

// A halt: asked for before the start, the homing waits (nothing moves, its time-out runs on); asked for
// during the search, it interrupts it: the drive stands, and the homing is aborted.
TEST(EposClient, AHaltHoldsOrStopsTheHoming) {  // SAFETY(epos-homing-halt)
  const EposParams p = switch_ahead(HomingMethod::home_switch_positive);
  Bench b(p);
  ASSERT_TRUE(b.up_and_ready());
  ASSERT_TRUE(b.halt);
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  b.run(1.0);
  EXPECT_EQ(b.dcu.homing_state(), HomingState::homing);
  EXPECT_EQ(b.epos.counters().homings, 0u);
  EXPECT_EQ(b.epos.true_position(), p.position);
  b.halt = false;  // released: it goes
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 10.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);

  // once more, halted in the search
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_negative)));  // the switch is behind now
  EXPECT_FALSE(b.dcu.homed());
  ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() < -6000; }, 1.0));
  b.halt = true;
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 0.05));
  EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
  // 6519 counts/s at 32595 counts/s^2: 0.2 s to stand, after the halt's few ms
  ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() == 0; }, 0.25));
  const double stood = b.epos.true_position();
  b.run(1.0);
  EXPECT_EQ(b.epos.true_position(), stood);
  EXPECT_FALSE(b.epos.homing());
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  EXPECT_FALSE(b.dcu.homed());
}

// A robot file that needs homing: no target reaches the drive before it is homed, nor after a homing
// that failed; once homed, the move is made.
TEST(EposClient, ATurntableThatNeedsHomingRefusesMovesUntilHomed) {  // SAFETY(epos-homing-required)
  Config c = config();
  c.require_homing = true;
  EposParams p = switch_ahead(HomingMethod::home_switch_positive);
  p.home_switch_present = false;
  Bench b(p, c);
  ASSERT_TRUE(b.up_and_ready());
  b.target = 1.0f, b.halt = false;
  b.run(1.0);
  EXPECT_EQ(b.epos.counters().target_writes, 0u);
  EXPECT_EQ(b.epos.true_position(), p.position);
  EXPECT_FALSE(b.dcu.target_reached());
  // a homing that times out: still no move
  Homing h = switch_homing(HomingMethod::home_switch_positive);
  h.timeout_ticks = 500;
  ASSERT_TRUE(b.dcu.home(h));
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 1.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::timed_out);
  b.run(1.0);
  EXPECT_EQ(b.epos.counters().target_writes, 0u);
  EXPECT_EQ(b.epos.velocity(), 0);
  // homed where it stands: the move follows
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::actual_position)));
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 1.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);
  const double from = b.epos.true_position();
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  EXPECT_NEAR(b.epos.true_position() - from, std::lround(1.0 * kCountsPerRad) - kOffsetCounts, 1e-6);
}

// A drive that loses its reference (power cycled while the DCU runs on) is no longer homed: with homing
// required, the client sends no target in the drive's new, arbitrary frame until homed again.
TEST(EposClient, ADriveThatLosesItsReferenceIsNoLongerHomed) {  // SAFETY(epos-homing-referenced)
  Config c = config();
  c.require_homing = true;
  EposParams p;
  p.power_up_offset = 40000;
  Bench b(p, c);
  ASSERT_TRUE(b.up_and_ready());
  b.target = 0.5f, b.halt = false;
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::actual_position)));
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 1.0));
  ASSERT_EQ(b.dcu.homing_state(), HomingState::homed);
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  const double at = b.epos.true_position();
  b.target = 0.6f;  // the next target comes with the drive's restart
  b.epos.power_cycle();
  const uint32_t writes = b.epos.counters().target_writes;
  b.run(0.5);
  if (b.dcu.fault()) b.dcu.reset_fault();  // an exchange cut by the restart is a link fault
  b.run(1.0);
  EXPECT_EQ(b.dcu.homing_state(), HomingState::not_homed);
  EXPECT_EQ(b.epos.state(), EposSim::State::operation_enabled);
  EXPECT_EQ(b.epos.counters().target_writes, writes);
  EXPECT_EQ(b.epos.true_position(), at);
  // homed again: on to the target in the new frame
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::actual_position)));
  ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 10.0));
  EXPECT_NEAR(b.epos.true_position() - at, std::lround(0.6 * kCountsPerRad) - kOffsetCounts, 1e-6);
}

// A fault during the homing ends it at once as aborted: a fault of the drive (it stops on its quick-stop
// ramp), and a dead line (the drive halted when the line comes back). After the reset: profile position
// mode, not homed.
TEST(EposClient, AFaultAbortsTheHoming) {  // SAFETY(epos-homing-fault)
  const EposParams p = switch_ahead(HomingMethod::home_switch_positive);
  {
    Bench b(p);
    ASSERT_TRUE(b.up_and_ready());
    b.halt = false;
    ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
    ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() > 6000; }, 1.0));
    b.epos.inject_fault(0x8611);
    ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.05));
    b.run(0.02);
    EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
    b.run(0.5);
    EXPECT_EQ(b.epos.velocity(), 0);
    b.dcu.reset_fault();
    ASSERT_TRUE(b.up_and_ready());
    b.run(0.5);
    EXPECT_EQ(b.epos.mode(), kProfilePosition);
    EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
    EXPECT_EQ(b.epos.counters().homings, 1u);  // not started again by itself
    EXPECT_FALSE(b.epos.referenced());
  }
  {
    Bench b(p);
    ASSERT_TRUE(b.up_and_ready());
    b.halt = false;
    ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
    ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() > 6000; }, 1.0));
    b.dead = true;
    ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.2));
    EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
    b.dead = false;  // the line back: the drive is halted, its homing interrupted
    ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() == 0; }, 0.5));
    EXPECT_FALSE(b.epos.homing());
    EXPECT_FALSE(b.epos.referenced());
    b.dcu.reset_fault();
    ASSERT_TRUE(b.up_and_ready());
    EXPECT_EQ(b.epos.mode(), kProfilePosition);
    EXPECT_FALSE(b.dcu.homed());
  }
}

// The drive disabled during the search by someone else (a disable voltage): its homing stops with its
// enable, and the client says aborted at once rather than waiting for the time-out; it enables the drive
// again halted, in profile position mode.
TEST(EposClient, ADriveDisabledDuringTheHomingAbortsIt) {
  Bench b(switch_ahead(HomingMethod::home_switch_positive));
  ASSERT_TRUE(b.up_and_ready());
  b.halt = false;
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  ASSERT_TRUE(b.run_until([&] { return b.epos.velocity() > 6000; }, 1.0));
  b.epos.write_object(kControlword, 0, kCmdDisableVoltage);
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 0.05));
  EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
  ASSERT_TRUE(b.run_until([&] { return b.dcu.ready(); }, 0.5));
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  EXPECT_FALSE(b.epos.homing());
  EXPECT_FALSE(b.epos.referenced());
}

// A homing value the drive refuses (a switch speed above its maximal profile velocity): a value fault,
// the homing aborted before anything moved; after the reset, profile position mode, not homed.
TEST(EposClient, AHomingValueTheDriveRefusesAbortsTheHoming) {  // SAFETY(epos-homing-fault)
  EposParams p = switch_ahead(HomingMethod::home_switch_positive);
  p.max_profile_velocity = 150;  // 0x6099 sub 1 = 191 rpm: out of range
  Bench b(p);
  b.velocity = 0.1f;             // (95 rpm: within it)
  ASSERT_TRUE(b.up_and_ready());
  b.halt = false;
  ASSERT_TRUE(b.dcu.home(switch_homing(HomingMethod::home_switch_positive)));
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.2));
  EXPECT_TRUE(b.dcu.value_fault());
  EXPECT_EQ(b.dcu.last_error(), kErrRange);
  EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
  b.run(0.5);
  EXPECT_EQ(b.dcu.homing_state(), HomingState::aborted);
  EXPECT_EQ(b.epos.counters().homings, 0u);
  EXPECT_EQ(b.epos.true_position(), p.position);
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  b.dcu.reset_fault();
  ASSERT_TRUE(b.up_and_ready());
  EXPECT_FALSE(b.dcu.homed());
}

// Every value of a homing request is checked: refused, counted, and nothing of it reaches the drive;
// nor is a request taken during a fault or while another runs.
TEST(EposClient, AHomingRequestWithABadValueIsRefused) {  // SAFETY(epos-homing-values)
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  Bench b(switch_ahead(HomingMethod::home_switch_positive));
  ASSERT_TRUE(b.up_and_ready());
  b.halt = false;
  const Homing good = switch_homing(HomingMethod::home_switch_positive);
  std::vector<Homing> bad;
  for (float x : {nan, inf, -inf, 0.0f, -0.2f, 1e30f}) {
    Homing h = good;
    h.switch_speed = x, bad.push_back(h);
    h = good, h.zero_speed = x, bad.push_back(h);
    h = good, h.acceleration = x, bad.push_back(h);
  }
  for (float x : {nan, inf, -inf, 1e10f, -1e10f}) {
    Homing h = good;
    h.home_offset = x, bad.push_back(h);
  }
  for (int m : {37, 0, 7, -1}) {
    Homing h = good;
    h.method = HomingMethod(m), bad.push_back(h);
  }
  Homing h0 = good;
  h0.timeout_ticks = 0, bad.push_back(h0);
  for (const Homing& h : bad) {
    EXPECT_FALSE(b.dcu.home(h));
    b.run(0.02);
  }
  EXPECT_EQ(b.dcu.counters().refused_commands, bad.size());
  EXPECT_EQ(b.dcu.homing_state(), HomingState::not_homed);
  b.run(0.3);
  EXPECT_EQ(b.epos.mode(), kProfilePosition);
  EXPECT_EQ(b.epos.counters().homings, 0u);
  EXPECT_EQ(b.epos.homing_speed(1), 100u);  // the simulator's power-up values, untouched
  EXPECT_EQ(b.epos.homing_acceleration(), 1000u);
  EXPECT_EQ(b.epos.home_offset(), 0);
  // during a fault: refused (not counted as a bad value); after the reset: taken
  b.epos.inject_fault(0x5113);
  ASSERT_TRUE(b.run_until([&] { return b.dcu.fault(); }, 0.1));
  EXPECT_FALSE(b.dcu.home(good));
  EXPECT_EQ(b.dcu.counters().refused_commands, bad.size());
  b.dcu.reset_fault();
  ASSERT_TRUE(b.up_and_ready());
  ASSERT_TRUE(b.dcu.home(good));
  EXPECT_FALSE(b.dcu.home(good));  // one at a time
  ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 10.0));
  EXPECT_EQ(b.dcu.homing_state(), HomingState::homed);
}

// A time-out can come at any step of the procedure (standing, the objects, the mode, the start, the
// search): whichever, the drive ends in profile position mode and the DCU's moves go on.
TEST(EposClient, ATimeOutAtAnyStepLeavesTheDriveInProfilePositionMode) {  // SAFETY(epos-mode-checked)
  EposParams p;
  p.home_switch = 60000;  // (2 rad ahead: a search of 9 s)
  for (uint32_t ticks = 1; ticks <= 40; ++ticks) {
    SCOPED_TRACE(ticks);
    Bench b(p);
    ASSERT_TRUE(b.up_and_ready());
    b.target = 0, b.halt = false;
    b.run(0.05);
    Homing h = switch_homing(HomingMethod::home_switch_positive);
    h.timeout_ticks = ticks;
    ASSERT_TRUE(b.dcu.home(h));
    ASSERT_TRUE(b.run_until([&] { return ended(b.dcu); }, 0.1));
    EXPECT_EQ(b.dcu.homing_state(), HomingState::timed_out);
    b.run(0.3);
    EXPECT_EQ(b.epos.mode(), kProfilePosition);
    EXPECT_FALSE(b.epos.homing());
    b.target = 0.2f;
    ASSERT_TRUE(b.run_until([&] { return b.dcu.target_reached(); }, 5.0));
    EXPECT_NEAR(b.epos.position(), std::lround(0.2 * kCountsPerRad), 0.5);
  }
}
