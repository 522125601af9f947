#include "runtime/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <vector>

namespace flt {

bool WriteFileAtomically(const std::string& path, std::string_view content, std::string* error) {
  std::string tmpl = path + ".tmp.XXXXXX";
  std::vector<char> name(tmpl.begin(), tmpl.end());
  name.push_back('\0');
  int fd = mkstemp(name.data());
  if (fd < 0) {
    *error = path + ": cannot create a temporary file beside it: " + std::strerror(errno);
    return false;
  }
  const char* p = content.data();
  size_t left = content.size();
  while (left > 0) {
    ssize_t w = ::write(fd, p, left);
    if (w < 0) {
      if (errno == EINTR) continue;
      *error = path + ": write failed: " + std::strerror(errno);
      ::close(fd);
      ::unlink(name.data());
      return false;
    }
    p += w;
    left -= static_cast<size_t>(w);
  }
  if (::fsync(fd) != 0 || ::fchmod(fd, 0644) != 0) {
    *error = path + ": cannot flush: " + std::strerror(errno);
    ::close(fd);
    ::unlink(name.data());
    return false;
  }
  ::close(fd);
  if (std::rename(name.data(), path.c_str()) != 0) {
    *error = path + ": cannot rename the temporary file into place: " + std::strerror(errno);
    ::unlink(name.data());
    return false;
  }
  return true;
}

bool ReadWholeFile(const std::string& path, std::string* content, std::string* error) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    *error = path + ": cannot open: " + std::strerror(errno);
    return false;
  }
  content->clear();
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) content->append(buf, n);
  bool bad = std::ferror(f);
  std::fclose(f);
  if (bad) {
    *error = path + ": read error";
    return false;
  }
  return true;
}

}  // namespace flt
