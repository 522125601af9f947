#pragma once
// Reading the fields of a JSON input file with errors a user can act on: every semantic error
// names source:line:column of the offending value (or key) and its path ("drag.linear[1]"),
// an unknown key is refused with the list of known ones, numbers are checked finite and in
// range. The first error wins; after it every call is a no-op and ok() is false. Used by the
// plant file (sim/plant) and its airframe (runtime/airframe). May allocate (configuration).
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace flt {

class JsonFieldReader {
 public:
  using Path = std::vector<std::string>;
  // text: the JSON text the document was parsed from (for positions); must outlive the reader.
  JsonFieldReader(std::string_view text, const std::string& source, std::string* error)
      : text_(text), source_(source), error_(error) {}
  bool ok() const { return ok_; }
  const std::string& source() const { return source_; }
  std::string_view text() const { return text_; }

  void Fail(const Path& path, const std::string& msg);
  // "drag.linear[1]" ("top level" for the empty path).
  static std::string Name(const Path& path);
  // obj must be an object whose keys are all in known.
  void Keys(const nlohmann::json& obj, const Path& where, const std::set<std::string>& known);
  // obj[key], when present, a number in [lo, hi].
  void Number(const nlohmann::json& obj, const Path& where, const char* key, double lo, double hi, double* out);
  // obj[key], when present, an array of exactly n numbers in [lo, hi]; (*out)[i] set.
  template <class Vec>
  void Array(const nlohmann::json& obj, const Path& where, const char* key, size_t n, double lo, double hi, Vec* out) {
    if (!ok_ || !obj.contains(key)) return;
    Path p = where;
    p.push_back(key);
    const nlohmann::json& v = obj.at(key);
    if (!v.is_array() || v.size() != n) return Fail(p, "must be an array of " + std::to_string(n) + " numbers");
    for (size_t i = 0; i < n; ++i) {
      double x = 0;
      Value(v[i], Child(p, i), lo, hi, &x);
      if (!ok_) return;
      (*out)[static_cast<int>(i)] = x;
    }
  }
  // v an array of 1 to 1000 numbers in [lo, hi].
  void List(const nlohmann::json& v, const Path& p, double lo, double hi, std::vector<double>* out);
  void Value(const nlohmann::json& v, const Path& p, double lo, double hi, double* out);
  // obj[key], when present, a string ("" when absent).
  std::string String(const nlohmann::json& obj, const Path& where, const char* key);
  static Path Child(const Path& p, size_t index) {
    Path c = p;
    c.push_back(std::to_string(index));
    return c;
  }
  static Path Child(const Path& p, const std::string& key) {
    Path c = p;
    c.push_back(key);
    return c;
  }

 private:
  std::string_view text_;
  std::string source_;
  std::string* error_;
  bool ok_ = true;
};

}  // namespace flt
