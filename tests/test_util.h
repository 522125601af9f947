#pragma once
// Helpers shared by the tests: allocation counting (to prove the real-time path never
// allocates), temporary folders, running the CLI tools, and the location of ../shared.
#include <cstddef>
#include <string>

namespace flt::test {

// Counts calls of the global operator new made by the guarding thread while armed (other
// threads, e.g. a log writer, are not counted; this file replaces operator new for
// every test executable). Use: AllocationGuard g; ...code...; EXPECT_EQ(g.count(), 0u);
class AllocationGuard {
 public:
  AllocationGuard();
  ~AllocationGuard();
  size_t count() const;
};

// A fresh folder under the system temp dir, removed when the object goes away;
// FLOAT_KEEP_TEST_DIRS=1 keeps it (post-mortem of a failed SITL flight: its logs stay).
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

struct RunResult {
  int status = -1;
  std::string out;  // stdout and stderr together
};
// Runs build/bin/<tool> with a shell-quoted argument string.
RunResult RunTool(const std::string& tool, const std::string& args);

bool FileExists(const std::string& path);
std::string ReadFile(const std::string& path);
void WriteFile(const std::string& path, const std::string& content);

// A DDS domain no participant of this host is on, scanning from `start` (a per-process value):
// Fast-DDS's participant i of domain d binds the unicast ports 7410 + 250 d + 2 i (metatraffic)
// and 7411 + 250 d + 2 i (user data); a domain counts as free when none of the first 10 is
// bound. Tests that fly two processes on one domain use it, so that another suite running on
// the same host (or another test of this one) cannot join their flight. Returns start if none.
int FreeDdsDomain(int start, int lo = 1, int hi = 231);

// ../shared beside the checkout, or "" when it is absent (tests then GTEST_SKIP with why).
std::string SharedDir();

}  // namespace flt::test
