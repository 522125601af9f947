#include <cstdio>

#include "cli/commands.h"

namespace flt::cli {

std::vector<CommandAdder>& CommandRegistry() {
  static std::vector<CommandAdder> r;
  return r;
}

static std::string& ToolName() {
  static std::string n = "float";
  return n;
}
void SetToolName(const std::string& name) { ToolName() = name; }

int Fail(const std::string& cmd, const std::string& msg) {
  std::fprintf(stderr, "%s %s: %s\n", ToolName().c_str(), cmd.c_str(), msg.c_str());
  return 1;
}

}  // namespace flt::cli
