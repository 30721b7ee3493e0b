#pragma once
// Where `pmcsim device` sends its bytes: a pseudo-terminal it creates (with an optional stable
// symlink), a TCP endpoint it listens on, or a file. Sinks never block the emulator: a pty or TCP
// peer that cannot take a packet loses it, as a UART would, and the loss is counted.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace pmc::board {

class PacketSink {
 public:
  virtual ~PacketSink() = default;
  virtual void write(const std::uint8_t* data, std::size_t size) = 0;
  virtual void poll() {}  // accept pending TCP clients and the like
  virtual std::string describe()
      const = 0;            // "pty=/dev/pts/3", "tcp=127.0.0.1:5555", "file=out.bin"
  virtual void finish() {}  // flush; files are renamed from .partial here
  std::uint64_t dropped_packets() const { return dropped_; }

 protected:
  std::uint64_t dropped_ = 0;
};

// posix_openpt, raw mode at 460800 baud; the device keeps the slave open so the line discipline
// buffers until a reader arrives. link_path (optional) becomes a symlink to the slave.
std::unique_ptr<PacketSink> make_pty_sink(const std::string& link_path);
// "ADDR:PORT", loopback by default; port 0 picks a free one (describe() tells which).
std::unique_ptr<PacketSink> make_tcp_sink(const std::string& address_port);
std::unique_ptr<PacketSink> make_file_sink(const std::string& path);

}  // namespace pmc::board
