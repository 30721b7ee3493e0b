// TCP query server. Each session owns its socket and two fixed buffers; it reads what is there,
// answers every complete 16-byte request in one write, and reads again only after that write:
// memory per connection is bounded and a client that never reads stalls only itself.
// A periodic check closes connections that have not completed a valid request within the idle
// timeout.
#include <array>
#include <cstring>

#include "core.hpp"
#include "pmc/core/error.hpp"

namespace pmc::tracker::detail {
namespace {

using asio::ip::tcp;
using boost::system::error_code;

constexpr std::size_t kInBytes = 16 * protocol::kRequestBytes;
constexpr std::size_t kOutBytes =
    (kInBytes / protocol::kRequestBytes) * protocol::kMaxResponseBytes;

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Core& core, uint64_t id)
      : socket_(std::move(socket)), timer_(socket_.get_executor()), core_(core), id_(id) {
    ++core_.server_counters().connections_open;
  }
  ~Session() { --core_.server_counters().connections_open; }

  void start() {
    error_code ec;
    socket_.set_option(tcp::no_delay(true), ec);
    socket_.non_blocking(true, ec);  // synchronous sends below must never block the I/O thread
    last_request_s_ = host_now_s();
    arm_idle_check();
    read();
  }

 private:
  // async_read_some, not async_wait: Boost 1.74's reactor re-registers the descriptor (epoll_ctl)
  // for every wait, while a read after a drained socket just queues on the edge-triggered epoll.
  void read() {
    auto self = shared_from_this();
    socket_.async_read_some(asio::buffer(in_.data() + in_size_, in_.size() - in_size_),
                            [self](const error_code& ec, std::size_t n) { self->on_read(ec, n); });
  }

  void on_read(const error_code& ec, std::size_t n) {
    if (ec || closed_) return close();
    in_size_ += n;
    std::size_t used = 0;
    std::size_t out_size = 0;
    bool close_after = false;
    bool any_valid = false;
    // One clock reading for both: the reply's times (age, the scan-0 epoch on server_time_us's
    // clock) then round the same way in every reply.
    const uint64_t now_us = host_now_us();
    const double now_s = static_cast<double>(now_us) * 1e-6;
    while (in_size_ - used >= protocol::kRequestBytes && !close_after) {
      const protocol::StatsCounters stats = core_.stats();
      const protocol::Answer a = protocol::answer(in_.data() + used, core_.store(), now_s, now_us,
                                                  stats, out_.data() + out_size);
      count(a, out_.data() + out_size, now_us);
      used += protocol::kRequestBytes;
      out_size += a.bytes;
      close_after = a.close_after;
      any_valid = any_valid || !protocol::is_error(a.status);
    }
    std::memmove(in_.data(), in_.data() + used, in_size_ - used);
    in_size_ -= used;
    if (out_size == 0) return read();  // partial request: wait for the rest (or the idle timeout)
    // Only a valid request keeps the connection alive: a client sending nothing but malformed
    // requests is answered, then closed by the idle timeout like a silent one.
    if (any_valid) last_request_s_ = now_s;
    write(out_size, close_after);
  }

  // The reply goes out at once with a non-blocking send (no trip through the scheduler, which would
  // cost an extra epoll_wait); only what the kernel does not take right away is left to
  // async_write.
  void write(std::size_t size, bool close_after) {
    error_code ec;
    const std::size_t sent = socket_.write_some(asio::buffer(out_.data(), size), ec);
    if (ec && ec != asio::error::would_block && ec != asio::error::try_again) return close();
    if (sent == size) {
      if (close_after) return close();
      return read();
    }
    auto self = shared_from_this();
    asio::async_write(socket_, asio::buffer(out_.data() + sent, size - sent),
                      [self, close_after](const error_code& wec, std::size_t) {
                        if (wec || close_after) return self->close();
                        self->read();
                      });
  }

  void count(const protocol::Answer& a, const uint8_t* reply, uint64_t now_us) {
    auto& c = core_.server_counters();
    if (protocol::is_error(a.status)) {
      ++c.requests_bad;
    } else {
      ++c.queries_answered;
    }
    protocol::Response r;
    protocol::decode_response(reply, &r);
    core_.log_query(id_, r.request_id, a.status, r.age_us, now_us);
  }

  void arm_idle_check() {
    auto self = shared_from_this();
    timer_.expires_after(std::chrono::duration_cast<asio::steady_timer::duration>(
        std::chrono::duration<double>(core_.settings().idle_timeout_s / 4.0)));
    timer_.async_wait([self](const error_code& ec) {
      if (ec || self->closed_) return;
      if (host_now_s() - self->last_request_s_ > self->core_.settings().idle_timeout_s) {
        ++self->core_.server_counters().connections_timed_out;
        return self->close();
      }
      self->arm_idle_check();
    });
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    error_code ec;
    timer_.cancel();
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }

  tcp::socket socket_;
  asio::steady_timer timer_;
  Core& core_;
  uint64_t id_;
  std::array<uint8_t, kInBytes> in_{};
  std::array<uint8_t, kOutBytes> out_{};
  std::size_t in_size_ = 0;
  double last_request_s_ = 0.0;
  bool closed_ = false;
};

class AsioQueryServer : public QueryServer {
 public:
  AsioQueryServer(asio::io_context& io, Core& core) : acceptor_(io), retry_(io), core_(core) {
    const Endpoint& want = core.settings().listen;
    error_code ec;
    const auto address = asio::ip::make_address(want.host, ec);
    if (ec) throw bad_input("--listen: '" + want.host + "' is not a numeric IP address");
    const tcp::endpoint ep(address, want.port);
    acceptor_.open(ep.protocol(), ec);
    if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
    if (!ec) acceptor_.bind(ep, ec);
    if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
      throw runtime_failure("--listen: cannot listen on " + format_endpoint(want) + ": " +
                            ec.message());
  }

  Endpoint endpoint() const override {
    error_code ec;
    const auto ep = acceptor_.local_endpoint(ec);
    return Endpoint{ep.address().to_string(), ep.port()};
  }

  void start() override { accept(); }

 private:
  void accept() {
    acceptor_.async_accept([this](const error_code& ec, tcp::socket socket) {
      if (ec == asio::error::operation_aborted) return;
      if (ec) {
        // Out of descriptors or similar: back off briefly instead of spinning; sessions time out.
        retry_.expires_after(std::chrono::milliseconds(20));
        retry_.async_wait([this](const error_code& wec) {
          if (!wec) accept();
        });
        return;
      }
      ++core_.server_counters().connections_accepted;
      if (!peer_allowed(socket)) {
        ++core_.server_counters().connections_refused;
        error_code cec;
        socket.close(cec);  // no reply at all: a refused peer learns nothing about the estimate
        return accept();
      }
      std::make_shared<Session>(std::move(socket), core_, ++next_id_)->start();
      accept();
    });
  }

  bool peer_allowed(const tcp::socket& socket) const {
    error_code ec;
    const tcp::endpoint peer = socket.remote_endpoint(ec);
    return !ec && core_.allow().allows(peer.address().to_string());
  }

  tcp::acceptor acceptor_;
  asio::steady_timer retry_;
  Core& core_;
  uint64_t next_id_ = 0;
};

}  // namespace

std::unique_ptr<QueryServer> make_query_server(asio::io_context& io, Core& core) {
  return std::make_unique<AsioQueryServer>(io, core);
}

}  // namespace pmc::tracker::detail
