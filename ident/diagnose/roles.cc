#include "ident/diagnose/roles.h"

#include <algorithm>

namespace flt::diagnose {

const char* RoleName(Role r) {
  switch (r) {
    case Role::kUndeclared: return "undeclared";
    case Role::kCondition: return "condition";
    case Role::kResponse: return "response";
  }
  return "?";
}

Role ChannelRoles::of(const std::string& name) const {
  const auto it = role.find(name);
  return it == role.end() ? Role::kUndeclared : it->second;
}

namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

bool ValidName(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s)
    if (c == ',' || c == '=' || c == ' ' || c == '\t' || c == '#' || static_cast<unsigned char>(c) < 0x20) return false;
  return true;
}

// "a=b, c=d": calls f(key, value, column of key) for each entry; column is 0-based in `body`.
template <class F>
bool ForEntries(std::string_view body, size_t col0, const std::string& where, F f, std::string* error) {
  size_t pos = 0;
  while (pos <= body.size()) {
    size_t end = body.find(',', pos);
    if (end == std::string_view::npos) end = body.size();
    const std::string_view raw = body.substr(pos, end - pos);
    const size_t lead = raw.find_first_not_of(" \t");
    const std::string_view item = Trim(raw);
    const size_t col = col0 + pos + (lead == std::string_view::npos ? 0 : lead) + 1;
    if (!item.empty()) {
      const size_t eq = item.find('=');
      const std::string_view k = eq == std::string_view::npos ? item : Trim(item.substr(0, eq));
      const std::string_view v = eq == std::string_view::npos ? std::string_view{} : Trim(item.substr(eq + 1));
      if (eq == std::string_view::npos || !ValidName(k) || !ValidName(v)) {
        *error = where + ":" + std::to_string(col) + ": expected NAME=VALUE, got '" + std::string(item) + "'";
        return false;
      }
      std::string why;
      if (!f(std::string(k), std::string(v), &why)) {
        *error = where + ":" + std::to_string(col) + ": " + why;
        return false;
      }
    }
    if (end == body.size()) break;
    pos = end + 1;
  }
  return true;
}

bool RoleFromWord(const std::string& v, Role* r) {
  if (v == "condition") return *r = Role::kCondition, true;
  if (v == "response") return *r = Role::kResponse, true;
  return false;
}

}  // namespace

bool ParseRoleComments(std::string_view text, const std::string& source, ChannelRoles* out, std::string* error) {
  size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    ++line;
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view l = text.substr(pos, end - pos);
    size_t off = 0;
    if (line == 1 && l.substr(0, 3) == "\xEF\xBB\xBF") off = 3;  // byte-order mark
    const size_t hash = l.find_first_not_of(" \t", off);
    if (hash != std::string_view::npos && l[hash] == '#') {
      const size_t b = l.find_first_not_of(" \t", hash + 1);
      const std::string_view rest = b == std::string_view::npos ? std::string_view{} : l.substr(b);
      const std::string where = source + ":" + std::to_string(line);
      for (const std::string_view key : {std::string_view("roles:"), std::string_view("runtime:")}) {
        if (rest.substr(0, key.size()) != key) continue;
        const size_t col0 = b + key.size();
        const std::string_view body = l.substr(col0);
        const bool roles = key == "roles:";
        auto set = [&](const std::string& k, const std::string& v, std::string* why) {
          if (!roles) return out->runtime_name[k] = v, true;
          Role r;
          if (!RoleFromWord(v, &r)) {
            *why = "role of '" + k + "' must be condition or response, not '" + v + "'";
            return false;
          }
          out->role[k] = r;
          return true;
        };
        if (!ForEntries(body, col0, where, set, error)) return false;
      }
    }
    pos = end + 1;
  }
  return true;
}

bool ParseRoleOption(const std::string& spec, ChannelRoles* out, std::string* error) {
  const auto eq = spec.find('=');
  Role r;
  const std::string k = eq == std::string::npos ? "" : std::string(Trim(std::string_view(spec).substr(0, eq)));
  if (eq == std::string::npos || !ValidName(k) || !RoleFromWord(std::string(Trim(std::string_view(spec).substr(eq + 1))), &r)) {
    *error = "--role '" + spec + "': expected NAME=condition or NAME=response (e.g. --role current_a=response)";
    return false;
  }
  out->role[k] = r;
  return true;
}

bool ParseRuntimeNameOption(const std::string& spec, ChannelRoles* out, std::string* error) {
  const auto eq = spec.find('=');
  const std::string k = eq == std::string::npos ? "" : std::string(Trim(std::string_view(spec).substr(0, eq)));
  const std::string v = eq == std::string::npos ? "" : std::string(Trim(std::string_view(spec).substr(eq + 1)));
  if (!ValidName(k) || !ValidName(v)) {
    *error = "--runtime-name '" + spec + "': expected COLUMN=NAME (e.g. --runtime-name voltage_v=vbat)";
    return false;
  }
  out->runtime_name[k] = v;
  return true;
}

std::vector<std::string> FormatRoleComments(const std::vector<std::pair<std::string, Role>>& roles,
                                            const std::map<std::string, std::string>& runtime_names) {
  std::vector<std::string> out;
  std::string s;
  for (const auto& [k, r] : roles)
    if (r != Role::kUndeclared) s += (s.empty() ? "" : ", ") + k + "=" + RoleName(r);
  if (!s.empty()) out.push_back("roles: " + s);
  s.clear();
  for (const auto& [k, v] : runtime_names) s += (s.empty() ? "" : ", ") + k + "=" + v;
  if (!s.empty()) out.push_back("runtime: " + s);
  return out;
}

const std::vector<std::string>& RuntimeReadableChannels() {
  static const std::vector<std::string> names = {"vbat", "h_upper", "h_lower"};
  return names;
}

bool RuntimeReadable(const std::string& name) {
  const auto& n = RuntimeReadableChannels();
  return std::find(n.begin(), n.end(), name) != n.end();
}

}  // namespace flt::diagnose

namespace flt::diagnose {

bool ParseRoleCommentList(const std::vector<std::string>& comments, const std::string& source, ChannelRoles* out,
                          std::string* error) {
  std::string text;
  for (const auto& c : comments) text += "# " + c + "\n";
  return ParseRoleComments(text, source + " (comment line)", out, error);
}

void MergeRoles(const ChannelRoles& over, ChannelRoles* base) {
  for (const auto& [k, v] : over.role) base->role[k] = v;
  for (const auto& [k, v] : over.runtime_name) base->runtime_name[k] = v;
}

}  // namespace flt::diagnose
