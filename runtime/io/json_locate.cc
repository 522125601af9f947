#include "runtime/io/json_locate.h"

#include <cctype>

namespace flt {
namespace {

struct Scanner {
  std::string_view t;
  size_t i = 0;
  void Ws() {
    while (i < t.size() && std::isspace(static_cast<unsigned char>(t[i]))) ++i;
  }
  // Reads a string at i (on the opening quote); returns its raw contents (escapes kept).
  std::string_view String() {
    const size_t a = ++i;
    while (i < t.size() && t[i] != '"') i += t[i] == '\\' ? 2 : 1;
    const size_t b = i < t.size() ? i : t.size();
    if (i < t.size()) ++i;
    return t.substr(a, b - a);
  }
  // Skips one value at i.
  void Skip(int depth = 0) {
    Ws();
    if (i >= t.size() || depth > 256) return;
    const char c = t[i];
    if (c == '"') {
      String();
    } else if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      ++i;
      for (;;) {
        Ws();
        if (i >= t.size()) return;
        if (t[i] == close) {
          ++i;
          return;
        }
        if (t[i] == ',') {
          ++i;
          continue;
        }
        if (c == '{') {
          String();
          Ws();
          if (i < t.size() && t[i] == ':') ++i;
        }
        const size_t before = i;
        Skip(depth + 1);
        if (i == before) ++i;  // never stall on malformed text
      }
    } else {
      while (i < t.size() && t[i] != ',' && t[i] != '}' && t[i] != ']' && !std::isspace(static_cast<unsigned char>(t[i]))) ++i;
    }
  }
};

}  // namespace

size_t JsonValueOffset(std::string_view text, const std::vector<std::string>& path) {
  Scanner s{text};
  s.Ws();
  for (const std::string& key : path) {
    const size_t here = s.i;
    if (s.i >= text.size()) return here;
    if (text[s.i] == '{') {
      ++s.i;
      bool found = false;
      for (;;) {
        s.Ws();
        if (s.i >= text.size() || text[s.i] == '}') break;
        if (text[s.i] == ',') {
          ++s.i;
          continue;
        }
        if (text[s.i] != '"') break;
        const std::string_view k = s.String();
        s.Ws();
        if (s.i < text.size() && text[s.i] == ':') ++s.i;
        s.Ws();
        if (k == key) {
          found = true;
          break;
        }
        const size_t before = s.i;
        s.Skip();
        if (s.i == before) break;
      }
      if (!found) return here;
    } else if (text[s.i] == '[') {
      size_t want = 0;
      for (char c : key) {
        if (c < '0' || c > '9') return here;
        want = want * 10 + static_cast<size_t>(c - '0');
        if (want > text.size()) return here;
      }
      ++s.i;
      size_t k = 0;
      bool found = false;
      for (;;) {
        s.Ws();
        if (s.i >= text.size() || text[s.i] == ']') break;
        if (text[s.i] == ',') {
          ++s.i;
          continue;
        }
        if (k == want) {
          found = true;
          break;
        }
        const size_t before = s.i;
        s.Skip();
        if (s.i == before) break;
        ++k;
      }
      if (!found) return here;
    } else {
      return here;
    }
  }
  return s.i;
}

}  // namespace flt
