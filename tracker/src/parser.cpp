// Resynchronising parser. Candidates are tried at the front of a small buffer; when the front byte
// cannot start an acceptable packet it is skipped (a resync byte), so a packet that follows garbage
// is found as soon as its last byte arrives: resync within one packet length of the garbage's end.
#include "pmc/tracker/parser.hpp"

#include <cmath>
#include <cstring>

#include "pmc/core/error.hpp"

namespace pmc::tracker {

namespace fw = pmc::firmware;

PacketFormat parse_packet_format(const std::string& name) {
  if (name == "auto") return PacketFormat::kAuto;
  if (name == "paper") return PacketFormat::kPaper;
  if (name == "extended") return PacketFormat::kExtended;
  if (name == "pose") return PacketFormat::kPose;
  throw bad_input("--packet: '" + name +
                  "' is not a packet format (expected auto, paper, extended or pose)");
}

std::size_t packet_wire_bytes(PacketFormat format) {
  switch (format) {
    case PacketFormat::kPaper:
      return fw::kPaperPacketBytes;
    case PacketFormat::kExtended:
      return fw::kExtendedPacketBytes;
    case PacketFormat::kPose:
      return fw::kPosePacketBytes;
    case PacketFormat::kClock:
      return fw::kClockPacketBytes;
    case PacketFormat::kAuto:
      break;
  }
  return 0;
}

const char* packet_format_name(PacketFormat format) {
  switch (format) {
    case PacketFormat::kPaper:
      return "paper";
    case PacketFormat::kExtended:
      return "extended";
    case PacketFormat::kPose:
      return "pose";
    case PacketFormat::kClock:
      return "clock";
    case PacketFormat::kAuto:
      break;
  }
  return "auto";
}

StreamParser::StreamParser(PacketFormat format, ParserSettings settings)
    : format_(format), settings_(settings) {}

void StreamParser::feed(const uint8_t* data, std::size_t size, double host_time_s,
                        const Sink& sink) {
  counters_.bytes += size;
  while (size > 0) {
    const std::size_t n = std::min(size, buffer_.size() - size_);
    std::memcpy(buffer_.data() + size_, data, n);
    size_ += n;
    data += n;
    size -= n;
    while (step(host_time_s, sink) != Step::kNeedMore) {
    }
  }
}

void StreamParser::feed(const uint8_t* data, std::size_t size, double host_time_s,
                        std::vector<ParsedPacket>* out) {
  feed(data, size, host_time_s, [out](const ParsedPacket& p) { out->push_back(p); });
}

void StreamParser::discard_pending() {
  counters_.resync_bytes += size_;
  size_ = 0;
}

void StreamParser::consume(std::size_t n) {
  std::memmove(buffer_.data(), buffer_.data() + n, size_ - n);
  size_ -= n;
}

StreamParser::Step StreamParser::step(double host_time_s, const Sink& sink) {
  if (size_ == 0) return Step::kNeedMore;
  if (format_ != PacketFormat::kPaper) {
    bool framed = false;
    const Step s = try_sequenced(host_time_s, sink, &framed);
    if (s != Step::kSkipByte) return s;
    // A CRC-valid packet with bad content was consumed whole; nothing else to try here.
    if (framed) return Step::kSkipByte;
  }
  if (format_ == PacketFormat::kAuto || format_ == PacketFormat::kPaper) {
    const Step s = try_paper(host_time_s, sink);
    if (s != Step::kSkipByte) return s;
  }
  ++counters_.resync_bytes;
  consume(1);
  return Step::kSkipByte;
}

bool StreamParser::accepts(PacketFormat f) const {
  if (format_ == PacketFormat::kAuto) return f != PacketFormat::kAuto;
  if (f == PacketFormat::kClock) return format_ != PacketFormat::kPaper;
  return f == format_;
}

// The sequenced formats (extended, pose, clock) share the sync bytes and the CRC; the version byte
// after the sync tells them apart. *framed is set when a CRC-valid packet was consumed although
// rejected (bad content).
StreamParser::Step StreamParser::try_sequenced(double host_time_s, const Sink& sink, bool* framed) {
  for (std::size_t i = 0; i < 2; ++i) {
    if (i >= size_) return Step::kNeedMore;
    if (buffer_[i] != fw::kExtendedSync[i]) return Step::kSkipByte;
  }
  if (size_ < 3) return Step::kNeedMore;
  PacketFormat f = PacketFormat::kAuto;
  switch (buffer_[2]) {
    case fw::kExtendedVersion:
      f = PacketFormat::kExtended;
      break;
    case fw::kPoseVersion:
      f = PacketFormat::kPose;
      break;
    case fw::kClockVersion:
      f = PacketFormat::kClock;
      break;
    default:
      return Step::kSkipByte;
  }
  if (!accepts(f)) return Step::kSkipByte;
  const std::size_t n = packet_wire_bytes(f);
  if (size_ < n) return Step::kNeedMore;
  ParsedPacket p{fw::PacketData{}, f, host_time_s};
  const bool ok = f == PacketFormat::kExtended ? fw::decode_extended(buffer_.data(), &p.data)
                  : f == PacketFormat::kPose   ? fw::decode_pose(buffer_.data(), &p.data)
                                               : fw::decode_clock(buffer_.data(), &p.clock);
  if (!ok) {
    ++counters_.rejected;
    ++counters_.rejected_crc;
    return Step::kSkipByte;
  }
  if (f == PacketFormat::kClock) {
    p.data.seq = p.clock.seq;
    p.data.device_time_us = p.clock.device_time_us;
  }
  if ((f != PacketFormat::kClock && !plausible(p.data)) || !sequence_ok(p.data.seq)) {
    ++counters_.rejected;
    counters_.resync_bytes += n;
    consume(n);
    *framed = true;
    return Step::kSkipByte;
  }
  if (f == PacketFormat::kClock) {
    ++counters_.good_clock;
  } else {
    ++counters_.good;
    ++(f == PacketFormat::kExtended ? counters_.good_extended : counters_.good_pose);
  }
  sink(p);
  consume(n);
  return Step::kAccepted;
}

StreamParser::Step StreamParser::try_paper(double host_time_s, const Sink& sink) {
  if (size_ < fw::kPaperPacketBytes) return Step::kNeedMore;
  fw::PacketData d{};
  if (!fw::decode_paper(buffer_.data(), &d)) return Step::kSkipByte;
  if (!plausible(d)) {
    ++counters_.rejected;
    return Step::kSkipByte;
  }
  ++counters_.good;
  ++counters_.good_paper;
  sink(ParsedPacket{d, PacketFormat::kPaper, host_time_s});
  consume(fw::kPaperPacketBytes);
  return Step::kAccepted;
}

bool StreamParser::plausible(const fw::PacketData& d) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(d.t_mm[i]) || !std::isfinite(d.rate_rad_s[i])) {
      ++counters_.rejected_implausible;
      return false;
    }
  }
  double norm2 = 0.0;
  for (float c : d.q_wxyz) {
    if (!std::isfinite(c)) {
      ++counters_.rejected_implausible;
      return false;
    }
    norm2 += static_cast<double>(c) * static_cast<double>(c);
  }
  if (std::fabs(std::sqrt(norm2) - 1.0) > settings_.max_norm_error) {
    ++counters_.rejected_implausible;
    return false;
  }
  return true;
}

// Sequence rule: +1 is normal, +k (k < 32768) means k-1 lost, 0 is a duplicate (rejected),
// "backwards" (a restarted device or a stale replay) is rejected once and then followed.
bool StreamParser::sequence_ok(uint16_t seq) {
  if (!have_seq_) {
    have_seq_ = true;
    last_seq_ = seq;
    return true;
  }
  const uint16_t delta = static_cast<uint16_t>(seq - last_seq_);
  if (delta == 0) {
    ++counters_.rejected_sequence;
    return false;
  }
  last_seq_ = seq;
  if (delta >= 0x8000u) {
    ++counters_.rejected_sequence;
    return false;
  }
  counters_.lost += delta - 1u;
  return true;
}

}  // namespace pmc::tracker
