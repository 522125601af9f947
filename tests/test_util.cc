#include "tests/test_util.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <sys/stat.h>
#include <sys/wait.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>

namespace {
// Armed per thread: a guard counts the allocations of the thread that holds it, not those of
// the helper threads that own allocation by design (the log writer, the DDS outbox writer).
thread_local bool t_armed = false;
std::atomic<size_t> g_count{0};
}  // namespace

void* operator new(std::size_t n) {
  if (t_armed) g_count.fetch_add(1, std::memory_order_relaxed);
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
// The nothrow forms too, so that every plain new/delete pair goes through malloc/free here
// (otherwise ASan's own nothrow new meets this delete and reports a mismatch).
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (t_armed) g_count.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

namespace flt::test {

AllocationGuard::AllocationGuard() {
  g_count = 0;
  t_armed = true;
}
AllocationGuard::~AllocationGuard() { t_armed = false; }
size_t AllocationGuard::count() const { return g_count.load(); }

TempDir::TempDir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "float-test-XXXXXX").string();
  char* p = mkdtemp(tmpl.data());
  path_ = p ? p : "/tmp";
}
TempDir::~TempDir() {
  std::error_code ec;
  if (std::getenv("FLOAT_KEEP_TEST_DIRS")) return;  // post-mortem: the test's files stay
  std::filesystem::remove_all(path_, ec);
}

RunResult RunTool(const std::string& tool, const std::string& args) {
  RunResult r;
  std::string cmd = std::string(FLOAT_BIN_DIR) + "/" + tool + " " + args + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) r.out.append(buf, n);
  int st = pclose(f);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

bool FileExists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void WriteFile(const std::string& path, const std::string& content) {
  std::ofstream f(path, std::ios::binary);
  f << content;
}

std::string SharedDir() {
  std::string d = FLOAT_SHARED_DIR;
  return FileExists(d + "/DESIGN.md") ? d : "";
}

int FreeDdsDomain(int start, int lo, int hi) {
  auto bound = [](int port) {
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return false;
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<uint16_t>(port));
    const bool taken = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0;
    ::close(fd);
    return taken;
  };
  const int span = hi - lo + 1;
  for (int k = 0; k < span; ++k) {
    const int d = lo + ((start - lo) % span + 7 * k) % span;
    bool used = false;
    for (int i = 0; i < 10 && !used; ++i) used = bound(7410 + 250 * d + 2 * i) || bound(7411 + 250 * d + 2 * i);
    if (!used) return d;
  }
  return start;
}

}  // namespace flt::test
