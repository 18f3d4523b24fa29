// Checks and escaping for the short text fields of a model (object, grasp and view names, image
// paths, provenance) that end up in JSON exports, error messages and on terminals.
//
// - Utf8Problem: JSON (nlohmann) refuses to write invalid UTF-8, so every string a model holds
//   must be well-formed UTF-8 (no overlong forms, no surrogates, nothing above U+10FFFF).
// - TextProblem: a usable name or path: bounded length, valid UTF-8 and no control characters
//   (C0 U+0000..U+001F, DEL U+007F, C1 U+0080..U+009F), so it cannot move the cursor, ring the
//   bell, recolour or retitle a terminal, or split a line.
// - EscapeControl: the text safe to print, for output of text the checks never saw.
// - ForMessage: escaped and shortened, for quoting untrusted text inside an error message.
// - Lower: ASCII lower case, for file extensions, keywords and names compared without case.
#pragma once

#include <cstddef>
#include <string>

namespace aerograsp {

// Empty when `text` is well-formed UTF-8, else e.g. "is not valid UTF-8 (byte 0xff at offset 3)".
std::string Utf8Problem(const std::string& text);

// Empty when `text` has at most `max_bytes` bytes, is valid UTF-8 and holds no control
// character; else what is wrong, phrased to follow a field name ("is 300 bytes long, at most
// 256", "contains control character U+001B at offset 0").
std::string TextProblem(const std::string& text, size_t max_bytes);

// `text` with every control character (C0, DEL, C1) and every byte that is not part of valid
// UTF-8 written as \xNN (bytes) or \u00NN (C1 code points); everything else unchanged.
std::string EscapeControl(const std::string& text);

// EscapeControl(text), cut after `max_bytes` input bytes with "..." appended.
std::string ForMessage(const std::string& text, size_t max_bytes = 64);

// `s` with every character lowered by std::tolower (in the "C" locale: A-Z only; other bytes,
// UTF-8 included, unchanged).
std::string Lower(std::string s);

}  // namespace aerograsp
