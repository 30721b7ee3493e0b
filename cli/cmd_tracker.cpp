// pmcsim tracker: ingest a device stream, keep the newest estimate, answer queries over TCP.
#include <csignal>
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"
#include "pmc/tracker/service.hpp"

namespace {

using namespace pmc::tracker;

SourceSettings read_source(pmc::cli::Args& args) {
  SourceSettings s;
  const auto serial = args.get("--serial");
  const auto device = args.get("--device-tcp");
  const auto replay = args.get("--replay");
  const int given = (serial ? 1 : 0) + (device ? 1 : 0) + (replay ? 1 : 0);
  if (given != 1) {
    throw pmc::bad_input(
        "tracker: give exactly one of --serial DEV, --device-tcp ADDR:PORT, --replay FILE");
  }
  const long baud = args.get_int("--baud", 460800);
  if (baud <= 0 || baud > 4000000)
    throw pmc::bad_input("tracker: --baud=" + std::to_string(baud) + " out of range");
  s.baud = static_cast<int>(baud);
  s.fast = args.flag("--fast");
  s.format = parse_packet_format(args.get_or("--packet", "auto"));
  if (serial) {
    s.kind = SourceKind::kSerial;
    s.path = *serial;
  } else if (device) {
    s.kind = SourceKind::kDeviceTcp;
    s.device = parse_endpoint(*device, "--device-tcp");
    if (s.device.port == 0) throw pmc::bad_input("--device-tcp: port 0 is not a device endpoint");
  } else {
    s.kind = SourceKind::kReplay;
    s.path = *replay;
  }
  return s;
}

int run_tracker(pmc::cli::Args& args) {
  TrackerSettings t;
  t.source = read_source(args);
  t.listen = parse_endpoint(args.get_or("--listen", "127.0.0.1:0"), "--listen");
  if (const auto allow = args.get("--allow")) t.allow = split_allow_list(*allow);
  t.log_dir = args.get_or("--log-dir", "");
  t.stale_timeout_s = args.get_double("--stale-ms", 50.0) * 1e-3;
  t.idle_timeout_s = args.get_double("--idle-timeout-s", 2.0);
  const double log_mb = args.get_double("--log-max-mb", 64.0);
  if (!(log_mb > 0.0)) throw pmc::bad_input("tracker: --log-max-mb must be > 0");
  t.log_max_bytes = static_cast<std::size_t>(log_mb * 1048576.0);
  args.finish();
  std::signal(SIGPIPE, SIG_IGN);
  TrackerService service(t);
  std::cout << "listening=" << format_endpoint(service.listen_endpoint()) << std::endl;  // flushed
  service.run();
  const auto s = service.stats();
  std::cerr << "tracker: stopped; packets_good=" << s.packets_good
            << " packets_rejected=" << s.packets_rejected << " packets_lost=" << s.packets_lost
            << " queries_answered=" << s.queries_answered << "\n";
  return 0;
}

}  // namespace

PMC_REGISTER_COMMAND(
    "tracker", "serve the newest device orientation over TCP",
    "usage: pmcsim tracker (--serial DEV [--baud N] | --device-tcp ADDR:PORT | --replay FILE "
    "[--fast])\n"
    "                      [--packet auto|paper|extended|pose] [--listen ADDR:PORT] [--log-dir "
    "DIR]\n"
    "                      [--allow LIST] [--stale-ms 50] [--idle-timeout-s 2] [--log-max-mb 64]\n"
    "  --serial DEV         serial port or pty, raw 8N1 at --baud (default 460800)\n"
    "  --device-tcp A:P     connect to `pmcsim device --tcp` (reconnects)\n"
    "  --replay FILE        recorded bytes at 300 packets/s; --fast: all at start\n"
    "  --packet             packet format, auto-detected per packet by default (pose: pose and\n"
    "                       clock packets)\n"
    "  --listen A:P         query endpoint (default 127.0.0.1:0 = any free port)\n"
    "  --allow LIST         peers served, comma-separated addresses or ADDR/BITS prefixes;\n"
    "                       others are closed at once (default 127.0.0.0/8,::1: loopback only)\n"
    "  --log-dir DIR        packets.csv and queries.csv (bounded by --log-max-mb each)\n"
    "Prints listening=ADDR:PORT once queries are accepted; stops cleanly on SIGINT/SIGTERM.\n"
    "Protocol: docs/tracker-protocol.md",
    {"--fast"}, run_tracker);
