#include "runtime/io/json_fields.h"

#include <cctype>
#include <cmath>
#include <cstdio>

#include "runtime/io/json_locate.h"
#include "runtime/io/json_text.h"

namespace flt {

using nlohmann::json;

void JsonFieldReader::Fail(const Path& path, const std::string& msg) {
  if (!ok_) return;
  ok_ = false;
  *error_ = JsonPosition(text_, source_, JsonValueOffset(text_, path)) + ": " + Name(path) + ": " + msg;
}

std::string JsonFieldReader::Name(const Path& path) {
  std::string s;
  for (const auto& k : path) {
    if (!k.empty() && std::isdigit(static_cast<unsigned char>(k[0]))) s += "[" + k + "]";
    else s += (s.empty() ? "" : ".") + k;
  }
  return s.empty() ? "top level" : s;
}

void JsonFieldReader::Keys(const json& obj, const Path& where, const std::set<std::string>& known) {
  if (!ok_) return;
  if (!obj.is_object()) return Fail(where, "must be an object");
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (!known.count(it.key())) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      const Path p = Child(where, it.key());
      // Point at the key itself: the value's offset is past it, so back up to the quote.
      size_t at = JsonValueOffset(text_, p);
      const size_t q = text_.rfind('"' + it.key() + '"', at);
      if (q != std::string_view::npos) at = q;
      ok_ = false;
      *error_ = JsonPosition(text_, source_, at) + ": unknown key '" + Name(p) + "' (known: " + list + ")";
      return;
    }
}

void JsonFieldReader::Number(const json& obj, const Path& where, const char* key, double lo, double hi, double* out) {
  if (!ok_ || !obj.contains(key)) return;
  Value(obj.at(key), Child(where, key), lo, hi, out);
}

void JsonFieldReader::List(const json& v, const Path& p, double lo, double hi, std::vector<double>* out) {
  if (!ok_) return;
  if (!v.is_array() || v.empty() || v.size() > 1000) return Fail(p, "must be an array of 1 to 1000 numbers");
  out->clear();
  for (size_t i = 0; i < v.size(); ++i) {
    double x = 0;
    Value(v[i], Child(p, i), lo, hi, &x);
    if (!ok_) return;
    out->push_back(x);
  }
}

void JsonFieldReader::Value(const json& v, const Path& p, double lo, double hi, double* out) {
  if (!ok_) return;
  if (!v.is_number()) return Fail(p, "must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    char b[160];
    std::snprintf(b, sizeof b, "%g is outside [%g, %g]", x, lo, hi);
    return Fail(p, b);
  }
  *out = x;
}

std::string JsonFieldReader::String(const json& obj, const Path& where, const char* key) {
  if (!ok_ || !obj.contains(key)) return "";
  const Path p = Child(where, key);
  if (!obj.at(key).is_string()) {
    Fail(p, "must be a string");
    return "";
  }
  return obj.at(key).get<std::string>();
}

}  // namespace flt
