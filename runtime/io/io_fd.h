#pragma once
// Thin POSIX helpers for the bench links: a connected UDP socket, a raw serial line, and a
// bounded wait for readability. Configuration calls may allocate; WaitReadable does not.
#include <string>

namespace flt {

// A UDP socket connected to host:port (IPv4/IPv6 via getaddrinfo). -1 and *error on failure.
int OpenUdpClient(const std::string& host, int port, std::string* error);
// Opens a serial device (or any character device / pty) raw, 8N1, at `baud` (0: leave as is).
int OpenSerial(const std::string& path, int baud, std::string* error);
// Splits "host[:port]" (or "[v6]:port"); keeps *port when none is given. False on a bad port.
bool SplitHostPort(const std::string& s, std::string* host, int* port);
// Splits "path[@baud]"; keeps *baud when none is given.
bool SplitPathBaud(const std::string& s, std::string* path, int* baud);
// Waits up to timeout_ms (>= 0) for fd to become readable: 1 readable, 0 timeout, -1 error.
int WaitReadable(int fd, int timeout_ms) noexcept;
// Monotonic clock, seconds.
double MonotonicSeconds() noexcept;

}  // namespace flt
