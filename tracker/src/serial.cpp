// termios set-up of a serial port or pty: raw bytes, 8 data bits, no parity, 1 stop bit.
#include <fcntl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core.hpp"
#include "pmc/core/error.hpp"

namespace pmc::tracker::detail {
namespace {

speed_t speed_for(int baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    default:
      break;
  }
  throw bad_input("--baud: " + std::to_string(baud) +
                  " is not a supported rate (9600 19200 38400 57600 115200 230400 460800 500000 "
                  "921600 1000000 2000000)");
}

}  // namespace

int open_serial(const std::string& path, int baud) {
  const speed_t speed = speed_for(baud);
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw runtime_failure("--serial: cannot open " + path + ": " + std::strerror(errno));
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    throw runtime_failure("--serial: " + path + " is not a terminal: " + std::strerror(err));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    throw runtime_failure("--serial: cannot configure " + path + ": " + std::strerror(err));
  }
  ::tcflush(fd, TCIFLUSH);  // bytes queued before we configured the port may be at another rate
  return fd;
}

}  // namespace pmc::tracker::detail
