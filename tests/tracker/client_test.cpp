// Client library: reconnect to a restarted tracker, deadlines, split send/receive, pipelining,
// and the helpers behind `pmcsim query` (axis-angle, percentiles).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <optional>

#include "pmc/tracker/client.hpp"
#include "raw_socket.hpp"
#include "running_service.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace pr = pmc::tracker::protocol;

TEST(Client, ReconnectsToARestartedTracker) {
  TrackerSettings s;
  std::optional<RunningService> first(std::in_place, s);
  const Endpoint ep = first->endpoint();
  QueryClient c(ep);
  ASSERT_TRUE(c.query(5.0));
  EXPECT_EQ(c.connects(), 1u);
  first.reset();  // tracker gone
  EXPECT_FALSE(c.query(0.2));
  EXPECT_FALSE(c.connected());
  s.listen = ep;  // same port again
  RunningService second(s);
  const auto r = c.query(5.0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, pr::ResponseStatus::kNoData);
  EXPECT_EQ(c.connects(), 2u);
}

TEST(Client, SplitSendAndReceiveSkipsOlderReplies) {
  RunningService rs(TrackerSettings{});
  QueryClient c(rs.endpoint());
  ASSERT_TRUE(c.connect(5.0));
  const auto a = c.send_query();
  const auto b = c.send_query();
  ASSERT_TRUE(a && b);
  const auto r = c.receive(*b, 5.0);  // the reply to `a` is read and dropped
  ASSERT_TRUE(r);
  EXPECT_EQ(r->request_id, *b);
  const auto st = c.stats(5.0);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->queries_answered, 2u);
}

TEST(Client, PipelinedRequestsAnsweredInOrder) {
  RunningService rs(TrackerSettings{});
  const int fd = connect_loopback(rs.port());
  ASSERT_GE(fd, 0);
  uint8_t req[3 * 16];
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 10}, req);
  pr::encode_request(pr::Request{1, pr::RequestType::kStats, 11}, req + 16);
  pr::encode_request(pr::Request{1, pr::RequestType::kOrientation, 12}, req + 32);
  ASSERT_TRUE(send_all(fd, req, sizeof req));
  const auto out = recv_upto(fd, 48 + 128 + 48, 5000);
  ASSERT_EQ(out.size(), 224u);
  pr::Response r;
  ASSERT_TRUE(pr::decode_response(out.data(), &r));
  EXPECT_EQ(r.request_id, 10u);
  ASSERT_TRUE(pr::decode_response(out.data() + 48, &r));
  EXPECT_EQ(r.request_id, 11u);
  EXPECT_EQ(r.status, pr::ResponseStatus::kStatsOk);
  ASSERT_TRUE(pr::decode_response(out.data() + 176, &r));
  EXPECT_EQ(r.request_id, 12u);
  ::close(fd);
}

TEST(Client, UnreachableServerFailsWithinTheDeadline) {
  QueryClient c(Endpoint{"127.0.0.1", 1});
  EXPECT_FALSE(c.connect(0.5));
  EXPECT_FALSE(c.query(0.5));
  EXPECT_FALSE(c.stats(0.5));
}

TEST(QueryHelpers, AxisAngleFromAbsW) {
  const float q[4] = {-0.5f, 0.5f, -0.5f,
                      0.5f};  // 240 deg about (1,-1,1) = 120 deg about (-1,1,-1)
  const AxisAngle a = axis_angle_deg(q);
  EXPECT_NEAR(a.angle_deg, 120.0, 1e-9);
  EXPECT_NEAR(a.axis[0], -1.0 / std::sqrt(3.0), 1e-9);
  EXPECT_NEAR(a.axis[1], 1.0 / std::sqrt(3.0), 1e-9);
  const float identity[4] = {1.0f, 0.0f, 0.0f, 0.0f};
  EXPECT_EQ(axis_angle_deg(identity).angle_deg, 0.0);
  const float half_turn[4] = {0.0f, 0.0f, 0.0f, 2.0f};  // not unit: normalised
  EXPECT_NEAR(axis_angle_deg(half_turn).angle_deg, 180.0, 1e-9);
  EXPECT_EQ(axis_angle_deg(half_turn).axis[2], 1.0);
}

TEST(QueryHelpers, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 1000; i >= 1; --i) v.push_back(i);
  const LatencySummary s = summarize_latencies(v);
  EXPECT_EQ(s.p50_us, 500.0);
  EXPECT_EQ(s.p99_us, 990.0);
  EXPECT_EQ(s.p999_us, 999.0);
  EXPECT_EQ(s.max_us, 1000.0);
  EXPECT_EQ(summarize_latencies({}).max_us, 0.0);
}
