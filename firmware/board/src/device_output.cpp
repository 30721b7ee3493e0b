#include "pmc/board/device_output.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <vector>

#include "pmc/core/error.hpp"

namespace pmc::board {
namespace {

std::string sys_error(const std::string& what) { return what + ": " + std::strerror(errno); }

void set_raw(int fd) {
  termios t{};
  if (tcgetattr(fd, &t) != 0) throw runtime_failure(sys_error("pty: tcgetattr"));
  cfmakeraw(&t);
  cfsetispeed(&t, B460800);
  cfsetospeed(&t, B460800);
  if (tcsetattr(fd, TCSANOW, &t) != 0) throw runtime_failure(sys_error("pty: tcsetattr"));
}

class PtySink : public PacketSink {
 public:
  explicit PtySink(std::string link) : link_(std::move(link)) {
    master_ = posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0)
      throw runtime_failure(sys_error("pty: posix_openpt/grantpt/unlockpt"));
    const char* name = ptsname(master_);
    if (!name) throw runtime_failure(sys_error("pty: ptsname"));
    path_ = name;
    slave_ = open(path_.c_str(), O_RDWR | O_NOCTTY);
    if (slave_ < 0) throw runtime_failure(sys_error("pty: open " + path_));
    set_raw(slave_);
    fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
    if (!link_.empty()) {
      std::error_code ec;
      std::filesystem::remove(link_, ec);
      std::filesystem::create_symlink(path_, link_, ec);
      if (ec)
        throw runtime_failure("pty: cannot create symlink " + link_ + " -> " + path_ + ": " +
                              ec.message());
    }
  }
  ~PtySink() override {
    if (!link_.empty()) {
      std::error_code ec;
      std::filesystem::remove(link_, ec);
    }
    close(slave_);
    close(master_);
  }
  void write(const std::uint8_t* data, std::size_t size) override {
    const ssize_t n = ::write(master_, data, size);
    if (n != ssize_t(size))
      ++dropped_;  // a full line discipline loses the packet, like a UART overrun
  }
  std::string describe() const override { return "pty=" + path_; }

 private:
  std::string link_, path_;
  int master_ = -1, slave_ = -1;
};

class TcpSink : public PacketSink {
 public:
  explicit TcpSink(const std::string& address_port) {
    const auto colon = address_port.rfind(':');
    if (colon == std::string::npos)
      throw bad_input("--tcp: '" + address_port + "' is not ADDR:PORT");
    const std::string host = address_port.substr(0, colon),
                      port_text = address_port.substr(colon + 1);
    char* end = nullptr;
    const long port = std::strtol(port_text.c_str(), &end, 10);
    if (port_text.empty() || *end != '\0' || port < 0 || port > 65535)
      throw bad_input("--tcp: port '" + port_text + "' must be 0..65535");
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(std::uint16_t(port));
    if (inet_pton(AF_INET, host.empty() ? "127.0.0.1" : host.c_str(), &addr.sin_addr) != 1)
      throw bad_input("--tcp: address '" + host + "' is not an IPv4 address");
    listen_ = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    const int one = 1;
    setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (bind(listen_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
        listen(listen_, 4) != 0)
      throw runtime_failure(sys_error("--tcp: cannot listen on " + address_port));
    socklen_t len = sizeof addr;
    getsockname(listen_, reinterpret_cast<sockaddr*>(&addr), &len);
    char buf[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &addr.sin_addr, buf, sizeof buf);
    endpoint_ = std::string(buf) + ":" + std::to_string(ntohs(addr.sin_port));
  }
  ~TcpSink() override {
    for (int c : clients_) close(c);
    close(listen_);
  }
  void poll() override {
    for (int c; (c = accept4(listen_, nullptr, nullptr, SOCK_NONBLOCK)) >= 0;) {
      const int one = 1;
      setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      clients_.push_back(c);
    }
  }
  void write(const std::uint8_t* data, std::size_t size) override {
    if (clients_.empty()) ++dropped_;
    for (std::size_t i = 0; i < clients_.size();) {
      const ssize_t n = send(clients_[i], data, size, MSG_NOSIGNAL);
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) {
        close(clients_[i]);
        clients_.erase(clients_.begin() + long(i));
        continue;
      }
      if (n != ssize_t(size)) ++dropped_;
      ++i;
    }
  }
  std::string describe() const override { return "tcp=" + endpoint_; }

 private:
  int listen_ = -1;
  std::vector<int> clients_;
  std::string endpoint_;
};

class FileSink : public PacketSink {
 public:
  explicit FileSink(std::string path) : path_(std::move(path)), tmp_(path_ + ".partial") {
    f_ = std::fopen(tmp_.c_str(), "wb");
    if (!f_) throw runtime_failure(sys_error("--out: cannot open " + tmp_));
  }
  ~FileSink() override {
    if (f_) std::fclose(f_);
  }
  void write(const std::uint8_t* data, std::size_t size) override {
    if (std::fwrite(data, 1, size, f_) != size)
      throw runtime_failure(sys_error("--out: write " + tmp_));
  }
  std::string describe() const override { return "file=" + path_; }
  void finish() override {
    if (std::fclose(f_) != 0) throw runtime_failure(sys_error("--out: close " + tmp_));
    f_ = nullptr;
    std::filesystem::rename(tmp_, path_);
  }

 private:
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
};

}  // namespace

std::unique_ptr<PacketSink> make_pty_sink(const std::string& link_path) {
  return std::make_unique<PtySink>(link_path);
}
std::unique_ptr<PacketSink> make_tcp_sink(const std::string& a) {
  return std::make_unique<TcpSink>(a);
}
std::unique_ptr<PacketSink> make_file_sink(const std::string& path) {
  return std::make_unique<FileSink>(path);
}

}  // namespace pmc::board
