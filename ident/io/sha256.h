#pragma once
// SHA-256 of a byte string as lowercase hex (OpenSSL EVP), for model provenance.
#include <string>
#include <string_view>

namespace flt {
std::string Sha256Hex(std::string_view data);
}
