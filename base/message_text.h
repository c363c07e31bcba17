// Text from files quoted for error messages. Header only and below every layer (like error.h), so
// that the tensor file (ops/) and the dataset readers (lightloc/data/) quote alike.
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

namespace lightloc {

// `text` for an error message: in double quotes, non-printable bytes and quotes escaped (\xNN,
// \"), cut after `max_chars` characters with "..." so that bytes read from a file (a name, a
// header field) never reach a terminal raw.
inline std::string quoteForMessage(std::string_view text, size_t max_chars = 40) {
  std::string out = "\"";
  for (size_t i = 0; i < text.size(); ++i) {
    if (i == max_chars) return out + "\"...";
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += static_cast<char>(c);
    } else if (c < 0x20 || c >= 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out + "\"";
}

}  // namespace lightloc
