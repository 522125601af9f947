#include "runtime/io/io_fd.h"

#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstring>
#include <ctime>

namespace flt {

int OpenUdpClient(const std::string& host, int port, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const std::string svc = std::to_string(port);
  const int rc = getaddrinfo(host.c_str(), svc.c_str(), &hints, &res);
  if (rc != 0) {
    *error = "cannot resolve '" + host + "': " + gai_strerror(rc);
    return -1;
  }
  int fd = -1;
  std::string last = "no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) {
      last = std::strerror(errno);
      continue;
    }
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) break;
    last = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  freeaddrinfo(res);
  if (fd < 0) {
    *error = "cannot open UDP link to " + host + ":" + svc + ": " + last;
    return -1;
  }
  // A large receive buffer: the Net F/T streams up to 7000 records/s.
  const int buf = 1 << 21;
  ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &buf, sizeof buf);
  return fd;
}

static speed_t BaudConstant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    default: return 0;
  }
}

int OpenSerial(const std::string& path, int baud, std::string* error) {
  const int fd = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    *error = "cannot open serial device " + path + ": " + std::strerror(errno);
    return -1;
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) == 0) {
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (baud > 0) {
      const speed_t sp = BaudConstant(baud);
      if (sp == 0) {
        ::close(fd);
        *error = path + ": unsupported baud rate " + std::to_string(baud);
        return -1;
      }
      cfsetispeed(&tio, sp);
      cfsetospeed(&tio, sp);
    }
    if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
      *error = path + ": cannot configure the line: " + std::strerror(errno);
      ::close(fd);
      return -1;
    }
  }  // not a terminal (a FIFO in a test): use it as a byte stream
  return fd;
}

bool SplitHostPort(const std::string& s, std::string* host, int* port) {
  std::string h = s, p;
  if (!s.empty() && s[0] == '[') {
    const auto close = s.find(']');
    if (close == std::string::npos) return false;
    h = s.substr(1, close - 1);
    if (close + 1 < s.size()) {
      if (s[close + 1] != ':') return false;
      p = s.substr(close + 2);
    }
  } else if (const auto c = s.rfind(':'); c != std::string::npos) {
    h = s.substr(0, c);
    p = s.substr(c + 1);
  }
  if (h.empty()) return false;
  *host = h;
  if (!p.empty()) {
    int v = 0;
    auto [ptr, ec] = std::from_chars(p.data(), p.data() + p.size(), v);
    if (ec != std::errc() || ptr != p.data() + p.size() || v <= 0 || v > 65535) return false;
    *port = v;
  }
  return true;
}

bool SplitPathBaud(const std::string& s, std::string* path, int* baud) {
  const auto at = s.rfind('@');
  *path = s.substr(0, at);
  if (path->empty()) return false;
  if (at == std::string::npos) return true;
  const std::string b = s.substr(at + 1);
  int v = 0;
  auto [ptr, ec] = std::from_chars(b.data(), b.data() + b.size(), v);
  if (ec != std::errc() || ptr != b.data() + b.size() || v <= 0) return false;
  *baud = v;
  return true;
}

int WaitReadable(int fd, int timeout_ms) noexcept {
  pollfd p{fd, POLLIN, 0};
  for (;;) {
    const int r = ::poll(&p, 1, timeout_ms < 0 ? 0 : timeout_ms);
    if (r < 0 && errno == EINTR) return 0;  // a signal: let the caller look at its flags
    if (r < 0) return -1;
    if (r == 0) return 0;
    return (p.revents & (POLLIN | POLLHUP | POLLERR)) ? 1 : 0;
  }
}

double MonotonicSeconds() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace flt
