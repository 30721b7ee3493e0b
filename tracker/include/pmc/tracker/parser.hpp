#pragma once
// Streaming packet parser: bytes in (any chunking), validated packets out. Plain class, no I/O and
// no clock of its own, so the server and the in-process virtual loop run the very same code.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pmc/firmware/packet.hpp"

namespace pmc::tracker {

// kAuto, kPaper, kExtended and kPose select what a parser accepts; kClock only labels a parsed
// clock packet (accepted with every selection but kPaper: it comes with the sequenced formats).
enum class PacketFormat : uint8_t { kAuto = 0, kPaper = 1, kExtended = 2, kPose = 3, kClock = 4 };

// "auto" | "paper" | "extended" | "pose"; throws pmc::Error (bad input) naming the value otherwise.
PacketFormat parse_packet_format(const std::string& name);
const char* packet_format_name(PacketFormat format);

struct ParsedPacket {
  firmware::PacketData data;    // q bit-identical to the wire (clock: only seq and device_time_us)
  PacketFormat format;          // kPaper, kExtended, kPose or kClock: the format it arrived in
  double host_time_s;           // receive time of the chunk holding the packet's last byte
  firmware::ClockData clock{};  // kClock only
};

// An estimate (paper, extended or pose), as opposed to a clock packet.
inline bool is_estimate(PacketFormat format) {
  return format == PacketFormat::kPaper || format == PacketFormat::kExtended ||
         format == PacketFormat::kPose;
}
// Bytes on the wire of one packet of a concrete format (0 for kAuto).
std::size_t packet_wire_bytes(PacketFormat format);

struct ParserSettings {
  double max_norm_error = 1e-3;  // | |q| - 1 | above this -> rejected as implausible
};

// Every byte fed ends up in exactly one of: an accepted packet, resync_bytes, or pending().
struct ParserCounters {
  uint64_t bytes = 0;  // all bytes fed
  uint64_t good = 0;   // accepted estimates (good_paper + good_extended + good_pose)
  uint64_t good_paper = 0;
  uint64_t good_extended = 0;
  uint64_t good_pose = 0;
  uint64_t good_clock = 0;    // accepted clock packets: not estimates, not in `good`
  uint64_t rejected = 0;      // framed candidates that failed a check (sum of the three below)
  uint64_t rejected_crc = 0;  // sequenced: sync + version matched, CRC did not
  uint64_t rejected_implausible = 0;  // non-finite value or |q| off by more than max_norm_error
  uint64_t rejected_sequence = 0;     // sequenced: duplicate or backwards sequence number
  uint64_t resync_bytes = 0;          // bytes skipped while hunting for a packet boundary
  uint64_t lost = 0;  // packets missing according to sequence gaps (clock packets included)
};

class StreamParser {
 public:
  using Sink = std::function<void(const ParsedPacket&)>;

  explicit StreamParser(PacketFormat format = PacketFormat::kAuto, ParserSettings settings = {});

  // Consumes all `size` bytes; calls `sink` once per accepted packet, in stream order.
  void feed(const uint8_t* data, std::size_t size, double host_time_s, const Sink& sink);
  // Convenience for tests and the virtual loop: appends accepted packets to *out.
  void feed(const uint8_t* data, std::size_t size, double host_time_s,
            std::vector<ParsedPacket>* out);

  // Drops buffered partial bytes (counted as resync bytes): call when the byte stream restarts,
  // e.g. after a reconnect, so stale fragments never join new bytes.
  void discard_pending();

  const ParserCounters& counters() const { return counters_; }
  std::size_t pending() const { return size_; }
  PacketFormat format() const { return format_; }

 private:
  enum class Step { kNeedMore, kAccepted, kSkipByte };
  Step step(double host_time_s, const Sink& sink);
  Step try_sequenced(double host_time_s, const Sink& sink, bool* framed);
  Step try_paper(double host_time_s, const Sink& sink);
  bool plausible(const firmware::PacketData& d);
  bool sequence_ok(uint16_t seq);
  void consume(std::size_t n);

  PacketFormat format_;
  ParserSettings settings_;
  ParserCounters counters_;
  bool accepts(PacketFormat format) const;
  // Two packets' worth: enough to hold the longest candidate plus the bytes that follow it.
  std::array<uint8_t, 2 * firmware::kMaxPacketBytes> buffer_{};
  std::size_t size_ = 0;
  bool have_seq_ = false;
  uint16_t last_seq_ = 0;
};

}  // namespace pmc::tracker
