# Portable builds (issue 10 item 5).
#
# simd levels: the bit-exact golden suites of the hand-written SIMD kernels (sha256 / exact
# comparisons against librosa's outputs) once more with the run-time dispatch capped at each
# lower level (LODGE_MAX_SIMD, common/base/simd.h), so every kernel copy is held to the same
# golden bits on this machine. (The uncapped level runs in the suites' own tests.)
foreach(level baseline avx2)
  foreach(suite audio_golden_test chroma_test beat_test features_golden_test)
    add_test(NAME portable.simd_${level}.${suite} COMMAND ${suite})
    set_tests_properties(portable.simd_${level}.${suite} PROPERTIES
      ENVIRONMENT "LODGE_MAX_SIMD=${level}" LABELS "golden;portable" TIMEOUT 300)
  endforeach()
endforeach()
