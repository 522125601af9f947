#pragma once
// Where a value sits in JSON text: the byte offset of the value at a path of object keys and
// array indices ("drag", "linear", "1"), so that a semantic error in an input file can name its
// line and column like a syntax error does (JsonPosition in json_text.h). The text is assumed
// to be valid JSON (parse it first); a path that is not found gives the offset of the deepest
// part that was.
#include <string>
#include <string_view>
#include <vector>

namespace flt {

size_t JsonValueOffset(std::string_view text, const std::vector<std::string>& path);

}  // namespace flt
