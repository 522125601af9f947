#pragma once
// Writing an output file so that a failure never leaves a partial file behind: the content
// goes to a temporary file in the same folder, is flushed, and only then renamed over the
// target (rename is atomic on POSIX within one file system).
#include <string>
#include <string_view>

namespace flt {

// Writes `content` to `path` atomically. On failure returns false, sets *error to a message
// that names the file, and leaves neither the target nor a temporary file changed/behind.
bool WriteFileAtomically(const std::string& path, std::string_view content, std::string* error);

// Reads a whole file into *content. On failure returns false with a message naming the file.
bool ReadWholeFile(const std::string& path, std::string* content, std::string* error);

}  // namespace flt
