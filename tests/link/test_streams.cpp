// SerialPort (on a pseudo-terminal, which behaves like a USB serial adapter) and the in-memory
// pipe pair.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>

#include "svnav/error.hpp"
#include "svnav/link.hpp"

using namespace svnav;

namespace {

// Master side of a fresh pty; the slave path is what SerialPort opens.
struct Pty {
  int master = -1;
  std::string slave;
  Pty() {
    master = ::posix_openpt(O_RDWR | O_NOCTTY);
    REQUIRE(master >= 0);
    REQUIRE(::grantpt(master) == 0);
    REQUIRE(::unlockpt(master) == 0);
    slave = ::ptsname(master);
  }
  ~Pty() { close(); }
  void close() {
    if (master >= 0) ::close(master);
    master = -1;
  }
  std::vector<std::uint8_t> read_all(std::size_t expect) {
    std::vector<std::uint8_t> out;
    std::uint8_t buf[256];
    for (int i = 0; i < 100 && out.size() < expect; ++i) {
      pollfd p{master, POLLIN, 0};
      if (::poll(&p, 1, 20) <= 0) continue;
      const ssize_t n = ::read(master, buf, sizeof buf);
      if (n > 0) out.insert(out.end(), buf, buf + n);
    }
    return out;
  }
};

std::vector<std::uint8_t> read_stream(ByteStream& s, std::size_t expect) {
  std::vector<std::uint8_t> out;
  std::uint8_t buf[256];
  for (int i = 0; i < 100 && out.size() < expect; ++i) {
    const IoResult r = s.read(buf, sizeof buf, 20);
    out.insert(out.end(), buf, buf + r.bytes);
    if (r.closed) break;
  }
  return out;
}

}  // namespace

TEST_CASE("SerialPort on a pty passes every byte value unchanged in both directions", "[link]") {
  Pty pty;
  SerialPort port(pty.slave);
  CHECK(port.name() == pty.slave);
  // Bytes a cooked tty would eat or translate: NUL, CR, LF, ^C, ^D, XON/XOFF, DEL, 0xFF.
  std::vector<std::uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[i] = static_cast<std::uint8_t>(i);
  const IoResult w = port.write(all.data(), all.size());
  REQUIRE(w.bytes == all.size());
  CHECK(pty.read_all(256) == all);
  REQUIRE(::write(pty.master, all.data(), all.size()) == 256);
  CHECK(read_stream(port, 256) == all);
}

TEST_CASE("SerialPort read times out empty, and reports a vanished device as closed", "[link]") {
  Pty pty;
  SerialPort port(pty.slave);
  std::uint8_t buf[16];
  const IoResult idle = port.read(buf, sizeof buf, 0);
  CHECK(idle.bytes == 0);
  CHECK_FALSE(idle.closed);
  const IoResult waited = port.read(buf, sizeof buf, 10);
  CHECK(waited.bytes == 0);
  CHECK_FALSE(waited.closed);
  pty.close();  // like unplugging the USB adapter
  const IoResult gone = port.read(buf, sizeof buf, 10);
  CHECK(gone.closed);
}

TEST_CASE("SerialPort rejects missing devices, non-terminals and bad settings", "[link]") {
  try {
    SerialPort p("/dev/does-not-exist-svnav");
    FAIL("opened a missing device");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("/dev/does-not-exist-svnav") != std::string::npos);
  }
  const std::string file = std::string(SVNAV_BINARY_DIR) + "/not_a_tty.txt";
  std::ofstream(file) << "x";
  try {
    SerialPort p(file);
    FAIL("opened a regular file");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("not a terminal") != std::string::npos);
  }
  std::remove(file.c_str());
  SerialParams bad;
  bad.baud = 12345;
  try {
    bad.validate();
    FAIL("accepted 12345 baud");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("SerialParams.baud") != std::string::npos);
  }
  CHECK_THROWS_AS(serial_port_spec("/dev/ttyUSB0", bad), Error);
}

TEST_CASE("pipe pair is a null-modem cable with bounded buffers", "[link]") {
  StreamPair p = make_pipe_pair(8, "t");
  CHECK(p.a->name() == "t:a");
  const std::uint8_t msg[] = {1, 2, 3, 0, 5};
  CHECK(p.a->write(msg, 5).bytes == 5);
  std::uint8_t buf[16];
  IoResult r = p.b->read(buf, sizeof buf, 0);
  REQUIRE(r.bytes == 5);
  CHECK(std::memcmp(buf, msg, 5) == 0);
  CHECK(p.b->read(buf, sizeof buf, 0).bytes == 0);
  // A full buffer takes what fits, like a UART with nobody reading.
  const std::uint8_t big[12] = {};
  CHECK(p.b->write(big, 12).bytes == 8);
  // Closing one end: the other reads what is left, then closed; writes report closed.
  p.b.reset();
  r = p.a->read(buf, sizeof buf, 0);
  CHECK(r.bytes == 8);
  CHECK_FALSE(r.closed);
  CHECK(p.a->read(buf, sizeof buf, 0).closed);
  CHECK(p.a->write(msg, 1).closed);
  CHECK_THROWS_AS(make_pipe_pair(0), Error);
}
