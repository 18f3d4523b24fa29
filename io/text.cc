#include "io/text.h"

#include <cctype>
#include <cstdint>
#include <cstdio>

namespace aerograsp {
namespace {

// Length of the valid UTF-8 sequence starting at text[i] (its code point in *cp), or 0.
size_t DecodeUtf8(const std::string& text, size_t i, uint32_t* cp) {
  const auto byte = [&](size_t k) { return static_cast<uint8_t>(text[k]); };
  const uint8_t b0 = byte(i);
  if (b0 < 0x80) {
    *cp = b0;
    return 1;
  }
  size_t length;
  uint32_t min;
  if ((b0 & 0xE0) == 0xC0) {
    length = 2, min = 0x80, *cp = b0 & 0x1F;
  } else if ((b0 & 0xF0) == 0xE0) {
    length = 3, min = 0x800, *cp = b0 & 0x0F;
  } else if ((b0 & 0xF8) == 0xF0) {
    length = 4, min = 0x10000, *cp = b0 & 0x07;
  } else {
    return 0;
  }
  if (i + length > text.size()) return 0;
  for (size_t k = 1; k < length; ++k) {
    if ((byte(i + k) & 0xC0) != 0x80) return 0;
    *cp = (*cp << 6) | (byte(i + k) & 0x3F);
  }
  if (*cp < min || *cp > 0x10FFFF || (*cp >= 0xD800 && *cp <= 0xDFFF)) return 0;
  return length;
}

bool IsControl(uint32_t cp) { return cp < 0x20 || (cp >= 0x7F && cp <= 0x9F); }

std::string Hex(const char* format, unsigned value) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

}  // namespace

std::string Utf8Problem(const std::string& text) {
  uint32_t cp = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t length = DecodeUtf8(text, i, &cp);
    if (length == 0) {
      return "is not valid UTF-8 (byte " + Hex("0x%02x", static_cast<uint8_t>(text[i])) +
             " at offset " + std::to_string(i) + ")";
    }
    i += length;
  }
  return "";
}

std::string TextProblem(const std::string& text, size_t max_bytes) {
  if (text.size() > max_bytes) {
    return "is " + std::to_string(text.size()) + " bytes long, at most " +
           std::to_string(max_bytes);
  }
  const std::string utf8 = Utf8Problem(text);
  if (!utf8.empty()) return utf8;
  uint32_t cp = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t length = DecodeUtf8(text, i, &cp);
    if (IsControl(cp)) {
      return "contains control character " + Hex("U+%04X", cp) + " at offset " + std::to_string(i);
    }
    i += length;
  }
  return "";
}

std::string EscapeControl(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  uint32_t cp = 0;
  for (size_t i = 0; i < text.size();) {
    const size_t length = DecodeUtf8(text, i, &cp);
    if (length == 0 || (length == 1 && IsControl(cp))) {
      out += Hex("\\x%02x", static_cast<uint8_t>(text[i]));
      ++i;
    } else if (IsControl(cp)) {
      out += Hex("\\u%04x", cp);
      i += length;
    } else {
      out.append(text, i, length);
      i += length;
    }
  }
  return out;
}

std::string ForMessage(const std::string& text, size_t max_bytes) {
  if (text.size() <= max_bytes) return EscapeControl(text);
  return EscapeControl(text.substr(0, max_bytes)) + "...";
}

std::string Lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

}  // namespace aerograsp
