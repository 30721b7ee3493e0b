// libFuzzer: the request decoder and the server's answer() on arbitrary 16-byte requests (both
// versions), and the response decoders (version 1 and 2) on arbitrary bytes. Every request gets a
// decodable reply of a legal size whose status agrees with the decoder.
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "pmc/tracker/protocol.hpp"

namespace pr = pmc::tracker::protocol;

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static pmc::tracker::EstimateStore store;
  if (size >= 1 && data[0] == 0xEE && store.packet_count() == 0) {
    pmc::tracker::ParsedPacket p{};
    p.data.q_wxyz[0] = 1.0f;
    p.format = pmc::tracker::PacketFormat::kExtended;
    store.update(p);
  }
  if (size >= 1 && data[0] == 0xEF && store.clock().clock_packets == 0) {
    pmc::tracker::ParsedPacket c{};
    c.format = pmc::tracker::PacketFormat::kClock;
    c.clock = pmc::firmware::ClockData{1, 2000000u, 1000000u, pmc::firmware::kClockFlagScan0Valid};
    store.update(c);
    pmc::tracker::ParsedPacket p{};
    p.data.q_wxyz[0] = 1.0f;
    p.data.pose_flags = 1;
    p.data.device_time_us = 2100000u;
    p.format = pmc::tracker::PacketFormat::kPose;
    store.update(p);
  }
  for (std::size_t off = 0; off + pr::kRequestBytes <= size; off += pr::kRequestBytes) {
    pr::Request req;
    const pr::DecodeResult d = pr::decode_request(data + off, &req);
    uint8_t out[pr::kMaxResponseBytes];
    const pr::Answer a = pr::answer(data + off, store, 0.01, 1, pr::StatsCounters{}, out);
    check(a.bytes == pr::kResponseBytes || a.bytes == pr::kResponseV2Bytes ||
          a.bytes == pr::kStatsResponseBytes);
    pr::Response r;
    check(pr::decode_response(out, &r));
    check(pr::response_bytes(r) == a.bytes);
    check((a.bytes == pr::kResponseV2Bytes) == pr::decode_response_v2(out, &r));
    check(a.bytes != pr::kResponseV2Bytes || req.version == pr::kVersion2);
    check(r.status == a.status);
    check(r.request_id == req.request_id);
    check((d == pr::DecodeResult::kOk) == !pr::is_error(a.status));
    check(a.close_after ==
          (d == pr::DecodeResult::kBadMagic || d == pr::DecodeResult::kBadVersion));
  }
  if (size >= pr::kResponseBytes) {
    pr::Response r;
    pr::decode_response(data, &r);
    if (pr::decode_response(data, &r)) check(pr::response_bytes(r) >= pr::kResponseBytes);
    pr::StatsCounters s;
    if (size >= pr::kStatsResponseBytes) pr::decode_stats(data + pr::kResponseBytes, &s);
  }
  if (size >= pr::kResponseV2Bytes) {
    pr::Response r;
    if (pr::decode_response_v2(data, &r)) check(r.version == pr::kVersion2);
  }
  return 0;
}
