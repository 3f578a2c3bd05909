// Constants of the bundle file format (docs/architecture.md, "The bundle"): the __metadata__
// keys and their fixed values. Thread-safety: constants only.
#ifndef LODGE_COMMON_BUNDLE_FORMAT_H_
#define LODGE_COMMON_BUNDLE_FORMAT_H_

namespace lodge::bundle {

inline constexpr char kMetaFormat[] = "format";
inline constexpr char kMetaFormatVersion[] = "format_version";
inline constexpr char kMetaConfig[] = "config";          // ConfigToJson() text
inline constexpr char kMetaProvenance[] = "provenance";  // JSON text: sources, sha256, date
inline constexpr char kMetaUntrained[] = "untrained";    // "true" | "false"

inline constexpr char kFormatName[] = "lodge-bundle";
inline constexpr char kFormatVersion[] = "1";

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_FORMAT_H_
