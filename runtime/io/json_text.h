#pragma once
// Parsing JSON text from a named source (a file path) with errors a user can act on:
// "source:line:column: JSON syntax error: <reason>", line and column 1-based, at the byte where
// the parser stopped. Never throws.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace flt {

bool ParseJsonText(std::string_view text, const std::string& source, nlohmann::json* out, std::string* error);

// "source:line:column" of a byte offset into text.
std::string JsonPosition(std::string_view text, const std::string& source, size_t byte);

}  // namespace flt
