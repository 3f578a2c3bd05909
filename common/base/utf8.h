// UTF-8 validity for text that crosses the wire: a protobuf `string` field must hold valid UTF-8
// (proto3 parsers reject the whole message otherwise), but error messages quote file contents
// (an .npy header, a path on a Latin-1 file system) and peers send arbitrary bytes. Hand-written:
// the checks are those of the Unicode standard (§3.9, Table 3-7: no overlong forms, no
// surrogates, nothing above U+10FFFF), which is all protobuf's own validator applies, and no
// Debian library offers a one-function replacement.
#ifndef LODGE_COMMON_BASE_UTF8_H_
#define LODGE_COMMON_BASE_UTF8_H_

#include <string>
#include <string_view>

namespace lodge {

bool IsValidUtf8(std::string_view text);

// `text` with each ill-formed sequence (a maximal subpart, Unicode §3.9 "U+FFFD Substitution of
// Maximal Subparts") replaced by U+FFFD; valid text is returned unchanged.
std::string ToValidUtf8(std::string_view text);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_UTF8_H_
