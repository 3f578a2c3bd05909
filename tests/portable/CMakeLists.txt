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

# qemu: a default-flags `lodge` on emulated older CPUs (Haswell: AVX2, no AVX-512; Nehalem: no
# AVX): no SIGILL, features byte-identical, a dance byte-identical where the numerics match
# (qemu_portable_test.sh). SKIPs with the reason without qemu-user or in a native build.
# About 60 s of CPU under TCG emulation, so label heavy (not in the default suite; qemu-user is
# not a CI dependency): run it with `ctest -L portable` after `apt-get install qemu-user`.
add_test(NAME portable.qemu.older_cpus
  COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/qemu_portable_test.sh $<TARGET_FILE:lodge>
          ${LODGE_TEST_DATA_DIR}/golden/features/audio/click120.wav
          ${LODGE_TEST_DATA_DIR}/pipeline/features_300.npy
          ${CMAKE_CURRENT_BINARY_DIR}/qemu ${LODGE_NATIVE})
set_tests_properties(portable.qemu.older_cpus PROPERTIES
  SKIP_RETURN_CODE 77 LABELS "portable;heavy" TIMEOUT 600)
