// POSIX serial port. Hand-written on termios: no Debian library we use wraps serial ports
// (Boost.Asio would be a new dependency for ~100 lines).
#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "svnav/error.hpp"
#include "svnav/link.hpp"

namespace svnav {
namespace {

struct BaudEntry {
  int baud;
  speed_t speed;
};
constexpr BaudEntry kBauds[] = {{9600, B9600},     {19200, B19200},    {38400, B38400},
                                {57600, B57600},   {115200, B115200},  {230400, B230400},
                                {460800, B460800}, {500000, B500000},  {576000, B576000},
                                {921600, B921600}, {1000000, B1000000}};

bool find_speed(int baud, speed_t& out) {
  for (const BaudEntry& e : kBauds) {
    if (e.baud == baud) {
      out = e.speed;
      return true;
    }
  }
  return false;
}

std::string errno_text(int e) {
  return std::strerror(e);
}

}  // namespace

void SerialParams::validate() const {
  speed_t s;
  require(find_speed(baud, s),
          "SerialParams.baud must be a standard rate in 9600..1000000 (e.g. 115200), got " +
              std::to_string(baud));
}

SerialPort::SerialPort(const std::string& path, const SerialParams& params) : path_(path) {
  params.validate();
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw Error("serial port " + path + ": " + errno_text(errno));
  const auto fail = [&](const std::string& what, int e) {
    ::close(fd_);
    fd_ = -1;
    throw Error("serial port " + path + ": " + what + (e ? ": " + errno_text(e) : ""));
  };
  if (!::isatty(fd_)) fail("not a terminal device", 0);
  if (params.exclusive && ::ioctl(fd_, TIOCEXCL) != 0) fail("TIOCEXCL", errno);
  termios t{};
  if (::tcgetattr(fd_, &t) != 0) fail("tcgetattr", errno);
  ::cfmakeraw(&t);  // 8 data bits, no parity, no echo, no line editing, no CR/LF mapping
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS | CSIZE);
  t.c_cflag |= CS8 | CLOCAL | CREAD;
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 0;  // non-blocking reads; waiting is done with poll()
  t.c_cc[VTIME] = 0;
  speed_t speed = B115200;
  find_speed(params.baud, speed);
  if (::cfsetispeed(&t, speed) != 0 || ::cfsetospeed(&t, speed) != 0) fail("baud rate", errno);
  if (::tcsetattr(fd_, TCSANOW, &t) != 0) fail("tcsetattr", errno);
  ::tcflush(fd_, TCIOFLUSH);  // stale bytes from before we opened
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) {
    ::ioctl(fd_, TIOCNXCL);  // the exclusive flag outlives us if someone else holds the tty
    ::close(fd_);
  }
}

IoResult SerialPort::read(std::uint8_t* buf, std::size_t max, int timeout_ms) {
  IoResult r;
  pollfd p{fd_, POLLIN, 0};
  const int n = ::poll(&p, 1, timeout_ms < 0 ? 0 : timeout_ms);
  if (n < 0) {
    r.closed = errno != EINTR;
    return r;
  }
  if (n == 0) return r;
  if (p.revents & (POLLERR | POLLNVAL)) {
    r.closed = true;
    return r;
  }
  const ssize_t got = ::read(fd_, buf, max);
  if (got > 0) {
    r.bytes = static_cast<std::size_t>(got);
    return r;
  }
  if (got < 0 && (errno == EAGAIN || errno == EINTR)) return r;
  // EIO (unplugged USB adapter, pty master closed) or end of file with a hang-up: gone.
  r.closed = got < 0 || (p.revents & POLLHUP) != 0;
  return r;
}

IoResult SerialPort::write(const std::uint8_t* data, std::size_t n) {
  IoResult r;
  const ssize_t put = ::write(fd_, data, n);
  if (put >= 0) {
    r.bytes = static_cast<std::size_t>(put);
  } else if (errno != EAGAIN && errno != EINTR) {
    r.closed = true;
  }
  return r;
}

PortSpec serial_port_spec(const std::string& path, const SerialParams& params) {
  params.validate();
  PortSpec s;
  s.name = path;
  s.open = [path, params]() -> std::unique_ptr<ByteStream> {
    return std::make_unique<SerialPort>(path, params);
  };
  return s;
}

}  // namespace svnav
