// LeakSanitizer suppressions for the fuzzers and fuzz_regression_test, built into the executable
// (LSan calls __lsan_default_suppressions; harmless without ASan). Include from exactly one
// file per executable. Only leaks inside Debian's shared libraries, never in lodge code:
// - libsndfile 1.2 / libvorbis 1.3.7 leak the vorbis_info of a malformed Ogg stream whose
//   sf_open fails (found by fuzz_audio: regressions/audio/vorbis-leak-in-libvorbis.bin;
//   upstream xiph/vorbis#125 and libsndfile#1013 are this class). sf_open returns NULL, so
//   lodge has nothing to close (common/audio/audio_file.cc).
// lsan_suppressions.txt holds the same list for .ci/sanitize's other test binaries; keep the
// two equal.
#ifndef LODGE_TESTS_FUZZ_LSAN_SUPPRESSIONS_H_
#define LODGE_TESTS_FUZZ_LSAN_SUPPRESSIONS_H_

extern "C" const char* __lsan_default_suppressions() {
  return "leak:vorbis_info_init\n"
         "leak:libvorbis.so\n";
}

#endif  // LODGE_TESTS_FUZZ_LSAN_SUPPRESSIONS_H_
