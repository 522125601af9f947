#include "runtime/io/json_text.h"

namespace flt {

std::string JsonPosition(std::string_view text, const std::string& source, size_t byte) {
  int line = 1, col = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return source + ":" + std::to_string(line) + ":" + std::to_string(col);
}

bool ParseJsonText(std::string_view text, const std::string& source, nlohmann::json* out, std::string* error) {
  try {
    *out = nlohmann::json::parse(text);
    return true;
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1-based (the byte after the last one read); its message repeats the position
    // as "parse error at line L, column C: ": keep only the reason after it.
    std::string why = e.what();
    const size_t colon = why.find(": ", why.find("column"));
    if (colon != std::string::npos) why = why.substr(colon + 2);
    *error = JsonPosition(text, source, e.byte > 0 ? e.byte - 1 : 0) + ": JSON syntax error: " + why;
  } catch (const nlohmann::json::out_of_range& e) {
    // A number too large for a double ("number overflow parsing '1e999'"): the exception has
    // no position, so find the quoted literal in the text.
    const std::string why = e.what();
    const size_t a = why.find('\''), b = why.rfind('\'');
    size_t at = std::string_view::npos;
    if (a != std::string::npos && b > a + 1) at = text.find(why.substr(a + 1, b - a - 1));
    const size_t tag = why.find("] ");
    *error = (at == std::string_view::npos ? source : JsonPosition(text, source, at)) +
             ": JSON number error: " + (tag == std::string::npos ? why : why.substr(tag + 2));
  } catch (const nlohmann::json::exception& e) {
    *error = source + ": not valid JSON: " + e.what();
  }
  return false;
}

}  // namespace flt
