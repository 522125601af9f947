// The channel-role comments of a log (ident/diagnose/roles.h): any bytes are read or rejected
// with a message, never a crash; what FormatRoleComments writes is read back to the same roles.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/diagnose/roles.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::diagnose::ChannelRoles r;
  std::string err;
  if (flt::diagnose::ParseRoleComments(text, "fuzz.csv", &r, &err)) {
    std::vector<std::pair<std::string, flt::diagnose::Role>> list(r.role.begin(), r.role.end());
    std::string again;
    for (const auto& c : flt::diagnose::FormatRoleComments(list, r.runtime_name)) again += "# " + c + "\n";
    flt::diagnose::ChannelRoles back;
    if (!flt::diagnose::ParseRoleComments(again, "again.csv", &back, &err)) __builtin_trap();
    if (back.role != r.role || back.runtime_name != r.runtime_name) __builtin_trap();
  }
  flt::diagnose::ParseRoleOption(std::string(text), &r, &err);
  return 0;
}
