// Pseudo-terminal bridge. Written here rather than using libsimavrparts' uart_pty, whose
// uart_pty_stop() hangs and which runs its own thread in real time.
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>

#include "avrsim.hpp"
#include "svnav/error.hpp"

namespace svnav::avrsim {

PtyBridge::PtyBridge(const std::string& link_path) : link_path_(link_path) {
  master_fd_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_fd_ < 0) throw Error(std::string("PtyBridge: posix_openpt: ") + std::strerror(errno));
  char name[PATH_MAX];
  if (::grantpt(master_fd_) != 0 || ::unlockpt(master_fd_) != 0 ||
      ::ptsname_r(master_fd_, name, sizeof name) != 0) {
    const int e = errno;
    ::close(master_fd_);
    throw Error(std::string("PtyBridge: pty setup: ") + std::strerror(e));
  }
  slave_path_ = name;
  ::fcntl(master_fd_, F_SETFL, ::fcntl(master_fd_, F_GETFL) | O_NONBLOCK);
  // Hold the slave open in raw mode: no echo of the firmware's bytes back into it before a host
  // has configured the port, and no EIO on the master while the host has it closed.
  slave_fd_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
  termios t{};
  if (slave_fd_ < 0 || ::tcgetattr(slave_fd_, &t) != 0) {
    const int e = errno;
    if (slave_fd_ >= 0) ::close(slave_fd_);
    ::close(master_fd_);
    throw Error("PtyBridge: " + slave_path_ + ": " + std::strerror(e));
  }
  ::cfmakeraw(&t);
  ::tcsetattr(slave_fd_, TCSANOW, &t);
  if (!link_path_.empty()) {
    struct stat st;
    if (::lstat(link_path_.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) ::unlink(link_path_.c_str());
    if (::symlink(slave_path_.c_str(), link_path_.c_str()) != 0) {
      const int e = errno;
      ::close(slave_fd_);
      ::close(master_fd_);
      throw Error("PtyBridge: symlink " + link_path_ + ": " + std::strerror(e));
    }
  }
}

PtyBridge::~PtyBridge() {
  if (!link_path_.empty()) {
    char target[PATH_MAX];
    const ssize_t n = ::readlink(link_path_.c_str(), target, sizeof target - 1);
    if (n > 0 && slave_path_ == std::string(target, static_cast<std::size_t>(n))) {
      ::unlink(link_path_.c_str());
    }
  }
  ::close(slave_fd_);
  ::close(master_fd_);  // the host's open slave now reads EIO / POLLHUP: the port is gone
}

IoResult PtyBridge::read(std::uint8_t* buf, std::size_t max, int timeout_ms) {
  IoResult r;
  if (timeout_ms > 0) {
    pollfd p{master_fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return r;
  }
  const ssize_t n = ::read(master_fd_, buf, max);
  if (n > 0) r.bytes = static_cast<std::size_t>(n);
  return r;  // EAGAIN: nothing yet; the bridge itself never closes
}

IoResult PtyBridge::write(const std::uint8_t* data, std::size_t n) {
  IoResult r;
  const ssize_t put = ::write(master_fd_, data, n);
  if (put > 0) r.bytes = static_cast<std::size_t>(put);
  return r;
}

}  // namespace svnav::avrsim
