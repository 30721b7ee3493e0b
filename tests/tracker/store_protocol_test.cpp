// Store states on an explicit clock and the query protocol's pure encode/decode/answer.
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>

#include "pmc/core/error.hpp"
#include "pmc/tracker/protocol.hpp"
#include "pmc/tracker/store.hpp"
#include "stream_maker.hpp"

using namespace pmc::tracker;
namespace pr = pmc::tracker::protocol;

namespace {
ParsedPacket packet_at(double t, float w, PacketFormat f = PacketFormat::kExtended) {
  ParsedPacket p{};
  p.data.q_wxyz[0] = w;
  p.data.q_wxyz[1] = -0.6f;
  p.data.q_wxyz[2] = 0.0f;
  p.data.q_wxyz[3] = -0.0f;
  p.data.device_time_us = 123456u;
  p.format = f;
  p.host_time_s = t;
  return p;
}
}  // namespace

TEST(Store, NoDataThenOkThenStaleThenOk) {
  EstimateStore store;  // 50 ms default
  EXPECT_EQ(store.snapshot(0.0).status, EstimateStatus::kNoData);
  store.update(packet_at(1.0, -0.8f));
  EXPECT_EQ(store.snapshot(1.0).status, EstimateStatus::kOk);
  EXPECT_EQ(store.snapshot(1.049).status, EstimateStatus::kOk);
  const Snapshot stale = store.snapshot(1.051);
  EXPECT_EQ(stale.status, EstimateStatus::kStale);
  EXPECT_NEAR(stale.age_s, 0.051, 1e-12);
  EXPECT_EQ(stale.estimate.data.q_wxyz[0], -0.8f);  // a stale answer still carries the newest q
  store.update(packet_at(2.0, -0.8f));
  EXPECT_EQ(store.snapshot(2.01).status, EstimateStatus::kOk);
  EXPECT_EQ(store.packet_count(), 2u);
}

TEST(Store, KeepsQBitIdenticalSignAndNegativeZeroIncluded) {
  EstimateStore store(0.2);
  store.update(packet_at(0.0, -0.8f));
  const Snapshot s = store.snapshot(0.1);
  EXPECT_EQ(s.status, EstimateStatus::kOk);
  const float expect[4] = {-0.8f, -0.6f, 0.0f, -0.0f};
  EXPECT_EQ(std::memcmp(s.estimate.data.q_wxyz, expect, sizeof expect), 0);
  EXPECT_TRUE(s.estimate.has_device_time);
  store.update(packet_at(0.2, 0.8f, PacketFormat::kPaper));
  EXPECT_FALSE(store.snapshot(0.2).estimate.has_device_time);
}

TEST(Store, BadTimeoutIsBadInput) {
  EXPECT_THROW(EstimateStore(0.0), pmc::Error);
  EXPECT_THROW(EstimateStore(-1.0), pmc::Error);
}

TEST(Protocol, RequestGoldenBytes) {
  const std::array<uint8_t, 16> golden = {'P',  'M',  'C',  'Q',  0x01, 0x01, 0x00, 0x00,
                                          0x78, 0x56, 0x34, 0x12, 0x00, 0x00, 0x00, 0x00};
  std::array<uint8_t, 16> out{};
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 0x12345678u}, out.data());
  EXPECT_EQ(out, golden);
  pr::Request r;
  EXPECT_EQ(pr::decode_request(golden.data(), &r), pr::DecodeResult::kOk);
  EXPECT_EQ(r.request_id, 0x12345678u);
}

TEST(Protocol, AnswerCarriesStoredQAgeAndEchoedId) {
  EstimateStore store;
  store.update(packet_at(10.0, -0.8f));
  uint8_t req[16];
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 77}, req);
  uint8_t out[pr::kMaxResponseBytes];
  const pr::Answer a = pr::answer(req, store, 10.0012345, 999, {}, out);
  EXPECT_EQ(a.bytes, 48u);
  EXPECT_FALSE(a.close_after);
  EXPECT_EQ(out[0], 'P');
  EXPECT_EQ(out[3], 'R');
  pr::Response r;
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(r.status, pr::ResponseStatus::kOk);
  EXPECT_EQ(r.request_id, 77u);
  EXPECT_EQ(r.age_us, 1234u);
  EXPECT_EQ(r.server_time_us, 999u);
  EXPECT_EQ(r.device_time_us, 123456u);
  EXPECT_EQ(r.flags, pr::kFlagDeviceTime | pr::kFlagExtended);
  EXPECT_EQ(r.packet_count, 1u);
  const float expect[4] = {-0.8f, -0.6f, 0.0f, -0.0f};
  EXPECT_EQ(std::memcmp(r.q_wxyz, expect, sizeof expect), 0);
  // w at byte 12: -0.8f = 0xBF4CCCCD
  EXPECT_EQ(out[12], 0xCD);
  EXPECT_EQ(out[15], 0xBF);
}

TEST(Protocol, NoDataCarriesNoQuaternion) {
  EstimateStore store;
  uint8_t req[16];
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 5}, req);
  uint8_t out[pr::kMaxResponseBytes];
  pr::answer(req, store, 1.0, 0, {}, out);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(r.status, pr::ResponseStatus::kNoData);
  for (float c : r.q_wxyz) EXPECT_EQ(c, 0.0f);
}

TEST(Protocol, MalformedRequestsGetErrors) {
  EstimateStore store;
  uint8_t out[pr::kMaxResponseBytes];
  pr::Response r;
  uint8_t req[16];
  pr::encode_request(pr::Request{3, pr::RequestType::kOrientation, 9}, req);
  auto a = pr::answer(req, store, 0.0, 0, {}, out);
  ASSERT_TRUE(pr::decode_response(out, &r));
  EXPECT_EQ(a.status, pr::ResponseStatus::kBadVersion);
  EXPECT_TRUE(a.close_after);
  EXPECT_EQ(r.request_id, 9u);
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 9}, req);
  req[5] = 7;  // unknown type
  a = pr::answer(req, store, 0.0, 0, {}, out);
  EXPECT_EQ(a.status, pr::ResponseStatus::kBadRequest);
  EXPECT_FALSE(a.close_after);
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 9}, req);
  req[13] = 1;  // reserved must be zero
  EXPECT_EQ(pr::answer(req, store, 0.0, 0, {}, out).status, pr::ResponseStatus::kBadRequest);
  std::memcpy(req, "GET / HTTP/1.1\r\n", 16);
  a = pr::answer(req, store, 0.0, 0, {}, out);
  EXPECT_EQ(a.status, pr::ResponseStatus::kBadMagic);
  EXPECT_TRUE(a.close_after);
  EXPECT_TRUE(pr::is_error(a.status));
}

TEST(Protocol, StatsRoundTrip) {
  EstimateStore store;
  pr::StatsCounters s;
  s.packets_good = 1;
  s.packets_rejected = 2;
  s.resync_bytes = 3;
  s.packets_lost = 4;
  s.bytes_in = 5;
  s.queries_answered = 6;
  s.requests_bad = 7;
  s.connections_accepted = 8;
  s.connections_timed_out = 9;
  s.connections_open = 0x1122334455667788ull;
  uint8_t req[16];
  pr::encode_request(pr::Request{1, pr::RequestType::kStats, 3}, req);
  uint8_t out[pr::kMaxResponseBytes];
  const auto a = pr::answer(req, store, 0.0, 0, s, out);
  EXPECT_EQ(a.bytes, 128u);
  EXPECT_EQ(a.status, pr::ResponseStatus::kStatsOk);
  pr::StatsCounters back;
  pr::decode_stats(out + 48, &back);
  EXPECT_EQ(std::memcmp(&back, &s, sizeof s), 0);
  EXPECT_EQ(out[48 + 72], 0x88);
}

TEST(Protocol, RandomRequestsNeverCrashAndAlwaysAnswer) {
  std::mt19937 rng(1);
  EstimateStore store;
  store.update(packet_at(0.0, 0.8f));
  uint8_t out[pr::kMaxResponseBytes];
  for (int i = 0; i < 20000; ++i) {
    uint8_t req[16];
    for (auto& b : req) b = static_cast<uint8_t>(rng());
    if (i % 2) std::memcpy(req, "PMCQ", 4);
    const auto a = pr::answer(req, store, 0.01, 0, {}, out);
    pr::Response r;
    EXPECT_TRUE(pr::decode_response(out, &r));
    EXPECT_EQ(a.status, r.status);
  }
}
