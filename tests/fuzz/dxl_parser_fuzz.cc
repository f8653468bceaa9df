// libFuzzer target: arbitrary bytes through the packet parser (in fuzzer-chosen chunk sizes),
// and every packet it accepts through the emulated servos. Invariants: no crash or sanitizer
// report, bounded buffering, and an accepted packet re-encodes to bytes that parse back to it.
// Built and run by scripts/fuzz.sh; tests/fuzz/README.md.
#include <cstdint>
#include <cstdlib>

#include "pantilt/drivers/dxl_emulator.h"
#include "pantilt/drivers/protocol.h"

namespace dxl = pantilt::drivers::dxl;

namespace {
pantilt::drivers::DxlEmulator& Emulator() {
  static pantilt::drivers::DxlEmulator* emulator = [] {
    pantilt::drivers::DxlEmulator::Options options;
    pantilt::drivers::DxlEmulator::ServoConfig a, b;
    a.id = 1;
    b.id = 2;
    b.operating_mode = 1;
    options.servos = {a, b};
    return new pantilt::drivers::DxlEmulator(options);
  }();
  return *emulator;
}

void Check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const size_t chunk = 1 + data[0] % 32;
  dxl::PacketParser parser;
  for (size_t at = 1; at < size; at += chunk) {
    parser.Feed(data + at, std::min(chunk, size - at));
    dxl::Packet packet;
    dxl::PacketParser::Event event;
    while ((event = parser.Next(&packet)) != dxl::PacketParser::Event::kNeedMore) {
      Check(parser.buffered() <= dxl::kHeaderSize + dxl::kMaxPacketLength + chunk);
      if (event != dxl::PacketParser::Event::kPacket) continue;
      const dxl::Bytes again =
          packet.instruction == dxl::Instruction::kStatus
              ? dxl::EncodeStatus(packet.id, packet.error, packet.params)
              : dxl::EncodeInstruction(packet.id, packet.instruction, packet.params);
      dxl::PacketParser reparse;
      reparse.Feed(again.data(), again.size());
      dxl::Packet back;
      Check(reparse.Next(&back) == dxl::PacketParser::Event::kPacket);
      Check(back.id == packet.id && back.params == packet.params && back.error == packet.error);
      if (packet.instruction != dxl::Instruction::kStatus) {
        const dxl::Bytes reply = Emulator().Handle(packet);
        dxl::PacketParser replies;
        replies.Feed(reply.data(), reply.size());
        dxl::Packet status;
        while (replies.Next(&status) == dxl::PacketParser::Event::kPacket) {
          Check(status.instruction == dxl::Instruction::kStatus);
        }
        Check(replies.buffered() == 0);
        Emulator().AdvanceTime(0.001);
      }
    }
  }
  return 0;
}
