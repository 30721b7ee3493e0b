// Security of the query port (docs/RELIABILITY.md): loopback by default, an allow-list for remote
// scanners, malformed-only connections closed like idle ones, a bad allow-list rejected up front.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include "pmc/core/error.hpp"
#include "pmc/tracker/allow_list.hpp"
#include "pmc/tracker/client.hpp"
#include "pmc/tracker/service.hpp"
#include "raw_socket.hpp"
#include "running_service.hpp"

using namespace pmc::tracker;
using namespace pmc::tracker::test_support;
namespace pr = pmc::tracker::protocol;

namespace {

// A TCP connection to 127.0.0.1:port whose source address is `source` (any 127/8 address is
// local on Linux, so a second loopback address stands in for a remote scanner).
int connect_from(const char* source, uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in from{};
  from.sin_family = AF_INET;
  ::inet_pton(AF_INET, source, &from.sin_addr);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&from), sizeof from) != 0 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&to), sizeof to) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

std::vector<uint8_t> request(pr::RequestType type, uint32_t id, uint8_t version = pr::kVersion) {
  std::vector<uint8_t> r(pr::kRequestBytes);
  pr::encode_request(pr::Request{version, type, id}, r.data());
  return r;
}

}  // namespace

TEST(AllowList, LoopbackOnlyByDefault) {
  const TrackerSettings defaults;
  EXPECT_EQ(defaults.listen.host, "127.0.0.1");
  const AllowList a(defaults.allow, "--allow");
  for (const char* ok : {"127.0.0.1", "127.4.5.6", "::1", "::ffff:127.0.0.1"})
    EXPECT_TRUE(a.allows(ok)) << ok;
  for (const char* no :
       {"10.0.0.1", "192.168.1.20", "::2", "fe80::1", "::ffff:10.0.0.1", "", "localhost"})
    EXPECT_FALSE(a.allows(no)) << no;
}

TEST(AllowList, PrefixesAndSingleAddresses) {
  const AllowList a(split_allow_list("10.1.2.0/24,192.168.0.7,fd00::/8"), "--allow");
  EXPECT_TRUE(a.allows("10.1.2.0"));
  EXPECT_TRUE(a.allows("10.1.2.255"));
  EXPECT_FALSE(a.allows("10.1.3.1"));
  EXPECT_TRUE(a.allows("192.168.0.7"));
  EXPECT_FALSE(a.allows("192.168.0.8"));
  EXPECT_TRUE(a.allows("fd12::5"));
  EXPECT_FALSE(a.allows("fe00::5"));
  EXPECT_FALSE(a.allows("127.0.0.1"));  // an explicit list replaces the loopback default
  EXPECT_TRUE(AllowList({"0.0.0.0/0"}, "--allow").allows("203.0.113.9"));
}

TEST(AllowList, BadEntriesAreBadInputNamingTheEntry) {
  for (const char* bad : {"", "x", "10.1.2.0/33", "10.1.2.0/", "10.1.2.0/-1", "::/129",
                          "1.2.3.4/8x", "host.example"}) {
    try {
      AllowList({bad}, "--allow");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const pmc::Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(split_allow_list("a,,b").size(), 3u);
  TrackerSettings s;
  s.allow = {"10.0.0.0/40"};
  EXPECT_THROW(TrackerService{s}, pmc::Error);
}

TEST(Security, PeerOutsideTheAllowListIsClosedWithoutAReply) {
  TrackerSettings s;
  s.allow = {"127.0.0.1"};
  RunningService rs(s);
  const int outsider = connect_from("127.0.0.2", rs.port());
  ASSERT_GE(outsider, 0) << "cannot bind 127.0.0.2 on this host";
  const auto q = request(pr::RequestType::kOrientation, 1);
  send_all(outsider, q.data(), q.size());  // may fail once the close arrives: either way no reply
  bool eof = false;
  const auto got = recv_upto(outsider, pr::kResponseBytes, 5000, &eof);
  EXPECT_TRUE(got.empty());
  EXPECT_TRUE(eof);
  ::close(outsider);
  // The listed peer is served on the same port.
  QueryClient insider(rs.endpoint());
  const auto r = insider.query(5.0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, pr::ResponseStatus::kNoData);
  const auto st = insider.stats(5.0);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->queries_answered, 1u);  // the outsider's request was never answered
}

TEST(Security, ConnectionSendingOnlyMalformedRequestsIsClosedByTheIdleTimeout) {
  TrackerSettings s;
  s.idle_timeout_s = 0.3;
  RunningService rs(s);
  const int fd = connect_loopback(rs.port());
  ASSERT_GE(fd, 0);
  // Right magic and version, unknown type: answered BAD_REQUEST, connection kept for now.
  auto bad = request(pr::RequestType::kOrientation, 5);
  bad[pr::request_offset::kType] = 0x7F;
  int answered = 0;
  bool closed = false;
  for (int i = 0; i < 100 && !closed; ++i) {  // 100 x 100 ms: far beyond the 0.3 s idle timeout
    if (!send_all(fd, bad.data(), bad.size())) {
      closed = true;  // EPIPE / ECONNRESET: the server closed it
      break;
    }
    const auto reply = recv_upto(fd, pr::kResponseBytes, 100, &closed);
    if (reply.size() == pr::kResponseBytes) {
      pr::Response r;
      pr::decode_response(reply.data(), &r);
      EXPECT_EQ(r.status, pr::ResponseStatus::kBadRequest);
      ++answered;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!closed) recv_upto(fd, 1, 1, &closed);
  }
  ::close(fd);
  EXPECT_TRUE(closed) << "a stream of malformed requests kept the connection open";
  EXPECT_GE(answered, 1);
  QueryClient watcher(rs.endpoint());
  const auto st = watcher.stats(5.0);
  ASSERT_TRUE(st);
  EXPECT_GE(st->connections_timed_out, 1u);
  EXPECT_GE(st->requests_bad, static_cast<uint64_t>(answered));
}

TEST(Security, CliRejectsABadAllowListWithOneLineAndExitTwo) {
  const auto tmp = std::filesystem::temp_directory_path();
  const std::string replay = (tmp / "pmc_security_empty.bin").string();
  const std::string err =
      (tmp / ("pmc_security_err_" + std::to_string(::getpid()) + ".txt")).string();
  std::fclose(std::fopen(replay.c_str(), "w"));
  const std::string cmd =
      std::string(PMCSIM_EXE) + " tracker --replay " + replay + " --allow 10.0.0.0/99 2>" + err;
  const int rc = std::system(cmd.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  std::string text;
  std::FILE* f = std::fopen(err.c_str(), "r");
  for (int c; f != nullptr && (c = std::fgetc(f)) != EOF;) text.push_back(static_cast<char>(c));
  if (f != nullptr) std::fclose(f);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_NE(text.find("'10.0.0.0/99'"), std::string::npos) << text;
  std::remove(replay.c_str());
  std::remove(err.c_str());
}
