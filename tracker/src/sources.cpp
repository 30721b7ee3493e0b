// Ingest sources. Each reads on the service's io_context and hands bytes to Core::ingest; on a
// failure it reopens or reconnects after a pause, so a device that restarts is picked up again.
#include <array>
#include <fstream>
#include <iterator>

#include "core.hpp"
#include "pmc/core/error.hpp"

namespace pmc::tracker::detail {
namespace {

using boost::system::error_code;

asio::steady_timer::duration seconds(double s) {
  return std::chrono::duration_cast<asio::steady_timer::duration>(std::chrono::duration<double>(s));
}

class SerialSource : public Source {
 public:
  SerialSource(asio::io_context& io, Core& core, const SourceSettings& s)
      : stream_(io), timer_(io), core_(core), s_(s) {
    stream_.assign(
        open_serial(s.path, s.baud));  // the first open fails loudly: a wrong path is bad input
  }
  void start() override { read(); }

 private:
  void read() {
    stream_.async_read_some(asio::buffer(buf_), [this](const error_code& ec, std::size_t n) {
      if (ec == asio::error::operation_aborted) return;
      if (ec) return reopen_later();
      core_.ingest(buf_.data(), n);
      read();
    });
  }
  void reopen_later() {
    error_code ec;
    stream_.close(ec);
    core_.source_restarted();
    timer_.expires_after(seconds(s_.reconnect_interval_s));
    timer_.async_wait([this](const error_code& wec) {
      if (wec) return;
      try {
        stream_.assign(open_serial(s_.path, s_.baud));
        read();
      } catch (const std::exception&) {
        reopen_later();
      }
    });
  }
  asio::posix::stream_descriptor stream_;
  asio::steady_timer timer_;
  Core& core_;
  SourceSettings s_;
  std::array<uint8_t, 4096> buf_{};
};

class DeviceTcpSource : public Source {
 public:
  DeviceTcpSource(asio::io_context& io, Core& core, const SourceSettings& s)
      : socket_(io), resolver_(io), timer_(io), core_(core), s_(s) {}
  void start() override { connect(); }

 private:
  void connect() {
    resolver_.async_resolve(
        s_.device.host, std::to_string(s_.device.port),
        [this](const error_code& ec, const asio::ip::tcp::resolver::results_type& r) {
          if (ec) return retry_later();
          asio::async_connect(socket_, r, [this](const error_code& cec, const auto&) {
            if (cec) return retry_later();
            error_code oec;
            socket_.set_option(asio::ip::tcp::no_delay(true), oec);
            read();
          });
        });
  }
  void read() {
    socket_.async_read_some(asio::buffer(buf_), [this](const error_code& ec, std::size_t n) {
      if (ec == asio::error::operation_aborted) return;
      if (ec) return retry_later();
      core_.ingest(buf_.data(), n);
      read();
    });
  }
  void retry_later() {
    error_code ec;
    socket_.close(ec);
    core_.source_restarted();
    timer_.expires_after(seconds(s_.reconnect_interval_s));
    timer_.async_wait([this](const error_code& wec) {
      if (!wec) connect();
    });
  }
  asio::ip::tcp::socket socket_;
  asio::ip::tcp::resolver resolver_;
  asio::steady_timer timer_;
  Core& core_;
  SourceSettings s_;
  std::array<uint8_t, 4096> buf_{};
};

// Replays a recorded byte stream: at the device's packet rate in packet-sized chunks, or, with
// fast, all of it before the server starts answering.
class ReplaySource : public Source {
 public:
  ReplaySource(asio::io_context& io, Core& core, const SourceSettings& s)
      : timer_(io), core_(core), s_(s) {
    std::ifstream in(s.path, std::ios::binary);
    if (!in) throw bad_input("--replay: cannot read '" + s.path + "'");
    bytes_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    // Chunks of one packet of the stream's format: the selected one, or with auto the first
    // packet's (a sequenced stream starts with the sync bytes and its version byte).
    PacketFormat f = s.format;
    if (f == PacketFormat::kAuto) {
      f = PacketFormat::kPaper;
      if (bytes_.size() >= 3 && bytes_[0] == 0xA5 && bytes_[1] == 0x5A)
        f = bytes_[2] == firmware::kPoseVersion ? PacketFormat::kPose : PacketFormat::kExtended;
    }
    chunk_ = packet_wire_bytes(f);
    if (!(s.replay_rate_hz > 0.0)) throw bad_input("replay: replay_rate_hz must be > 0");
    if (s.fast) core_.ingest(bytes_.data(), bytes_.size());
  }
  void start() override {
    if (s_.fast) return;
    start_ = std::chrono::steady_clock::now();
    tick();
  }

 private:
  void tick() {
    const std::size_t at = sent_ * chunk_;
    if (at >= bytes_.size()) return;
    core_.ingest(bytes_.data() + at, std::min(chunk_, bytes_.size() - at));
    ++sent_;
    timer_.expires_at(start_ + seconds(static_cast<double>(sent_) / s_.replay_rate_hz));
    timer_.async_wait([this](const error_code& ec) {
      if (!ec) tick();
    });
  }
  asio::steady_timer timer_;
  Core& core_;
  SourceSettings s_;
  std::vector<uint8_t> bytes_;
  std::size_t chunk_ = firmware::kPaperPacketBytes;
  std::size_t sent_ = 0;
  std::chrono::steady_clock::time_point start_;
};

class NoSource : public Source {
 public:
  void start() override {}
};

}  // namespace

std::unique_ptr<Source> make_source(asio::io_context& io, Core& core, const SourceSettings& s) {
  switch (s.kind) {
    case SourceKind::kSerial:
      return std::make_unique<SerialSource>(io, core, s);
    case SourceKind::kDeviceTcp:
      return std::make_unique<DeviceTcpSource>(io, core, s);
    case SourceKind::kReplay:
      return std::make_unique<ReplaySource>(io, core, s);
    case SourceKind::kNone:
      break;
  }
  return std::make_unique<NoSource>();
}

}  // namespace pmc::tracker::detail
