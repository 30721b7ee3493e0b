#include "pmc/tracker/service.hpp"

#include <sys/resource.h>

#include <csignal>
#include <cstdio>
#include <vector>

#include "core.hpp"
#include "pmc/core/error.hpp"

namespace pmc::tracker {

using boost::system::error_code;
namespace asio = boost::asio;

namespace {
// Many abandoned connections must not exhaust descriptors before the idle timeout reaps them.
void raise_descriptor_limit() {
  rlimit lim{};
  if (::getrlimit(RLIMIT_NOFILE, &lim) == 0 && lim.rlim_cur < lim.rlim_max) {
    lim.rlim_cur = lim.rlim_max;
    ::setrlimit(RLIMIT_NOFILE, &lim);
  }
}
}  // namespace

struct TrackerService::Impl {
  explicit Impl(const TrackerSettings& s)
      : core(s),
        signals(io),
        flush_timer(io),
        source(detail::make_source(io, core, s.source)),
        server(detail::make_query_server(io, core)),
        endpoint(server->endpoint()) {
    // Registered before `listening=` is printed, so an early SIGTERM still shuts down cleanly.
    if (s.handle_signals) {
      signals.add(SIGINT);
      signals.add(SIGTERM);
    }
  }

  void arm_flush() {
    flush_timer.expires_after(std::chrono::seconds(1));
    flush_timer.async_wait([this](const error_code& ec) {
      if (ec) return;
      core.flush_logs();
      arm_flush();
    });
  }

  asio::io_context io{1};
  detail::Core core;
  asio::signal_set signals;
  asio::steady_timer flush_timer;
  std::unique_ptr<detail::Source> source;
  std::unique_ptr<detail::QueryServer> server;
  Endpoint endpoint;  // fixed once bound; read from any thread
};

TrackerService::TrackerService(const TrackerSettings& settings) {
  if (!(settings.idle_timeout_s > 0.0)) throw bad_input("tracker: idle_timeout_s must be > 0");
  raise_descriptor_limit();
  impl_ = std::make_unique<Impl>(settings);
}

TrackerService::~TrackerService() {
  if (impl_) impl_->core.close_logs();
}

Endpoint TrackerService::listen_endpoint() const { return impl_->endpoint; }

void TrackerService::run() {
  Impl& m = *impl_;
  if (m.core.settings().handle_signals) {
    m.signals.async_wait([&m](const error_code& ec, int) {
      if (!ec) m.io.stop();
    });
  }
  m.source->start();
  m.server->start();
  m.arm_flush();
  // Handlers do not throw by design; should one ever do, keep serving rather than die.
  for (;;) {
    try {
      m.io.run();
      break;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "tracker: handler failed: %s (continuing)\n", e.what());
    }
  }
  m.core.close_logs();
}

void TrackerService::stop() { impl_->io.stop(); }

protocol::StatsCounters TrackerService::stats() const { return impl_->core.stats(); }

void TrackerService::inject(const uint8_t* data, std::size_t size) {
  std::vector<uint8_t> copy(data, data + size);
  asio::post(impl_->io,
             [this, copy = std::move(copy)]() { impl_->core.ingest(copy.data(), copy.size()); });
}

}  // namespace pmc::tracker
