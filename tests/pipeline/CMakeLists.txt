# Test support shared with tests/diffusion: the tiny golden models as a LodgeModel.
add_library(lodge_pipeline_testing STATIC tiny_model.cc)
target_include_directories(lodge_pipeline_testing PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lodge_pipeline_testing PUBLIC lodge::pipeline lodge::bundle lodge::convert lodge_test_util
                      PRIVATE lodge_warnings lodge_options)

lodge_test(NAME pipeline_unit_test SOURCES pipeline_unit_test.cc LIBS lodge::pipeline LABELS golden
           TEST_LABELS "PlanSong.ShortSongs:Keyframes.ParseRestArrayTimeAndNpyRow:Genre.*:ValidateFeatures.*=unit")
lodge_test(NAME pipeline_golden_test SOURCES pipeline_golden_test.cc LIBS lodge::pipeline lodge_pipeline_testing
           LABELS golden TIMEOUT 300)
lodge_test(NAME generate_test SOURCES generate_test.cc LIBS lodge::pipeline lodge_pipeline_testing
           LABELS integration TIMEOUT 300)

# `lodge generate` end to end through the CLI: a tiny bundle converted once (fixture), then one
# success and the bad-input cases, each a clear message and a non-zero exit.
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/cli_generate)
set(GEN_DATA ${LODGE_TEST_DATA_DIR}/pipeline)
set(GEN_BUNDLE ${GEN_DIR}/tiny.safetensors)
file(MAKE_DIRECTORY ${GEN_DIR})
add_test(NAME cli.generate.make_bundle
  COMMAND ${CMAKE_COMMAND} -E env
    $<TARGET_FILE:lodge> convert --global ${LODGE_TEST_DATA_DIR}/golden/tiny_global/epoch=2999.ckpt
    --local ${LODGE_TEST_DATA_DIR}/golden/tiny_local/epoch=299.ckpt
    --normalizer ${LODGE_TEST_DATA_DIR}/golden/normalizer/Normalizer.pth -o ${GEN_BUNDLE})
set_tests_properties(cli.generate.make_bundle PROPERTIES FIXTURES_SETUP lodge_generate_bundle LABELS integration)

function(lodge_generate_cli_test name expect_rc expect_stderr)
  set(cmd $<TARGET_FILE:lodge> generate -m ${GEN_BUNDLE} --steps 2 -o ${GEN_DIR}/${name} ${ARGN})
  string(REPLACE ";" "|" cmd "${cmd}")  # run_cli.cmake splits on |
  add_test(NAME cli.generate.${name}
    COMMAND ${CMAKE_COMMAND} "-DCMD=${cmd}" -DEXPECT_RC=${expect_rc} "-DEXPECT_STDERR=${expect_stderr}"
            ${GEN_EXTRA} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
  set_tests_properties(cli.generate.${name} PROPERTIES FIXTURES_REQUIRED lodge_generate_bundle
                       LABELS integration TIMEOUT 300)
endfunction()

set(GEN_EXTRA -DEXPECT_FILE=${GEN_DIR}/ok/features_300.json)
lodge_generate_cli_test(ok 0 "features_300.npy: 300 frames" --features ${GEN_DATA}/features_300.npy
                        --genre Popping --keyframes ${GEN_DATA}/keyframes_ok.json --seed 5)
set(GEN_EXTRA "")
lodge_generate_cli_test(wrong_width 2 "34 dims per frame.*35" --features ${GEN_DATA}/features_width34.npy)
lodge_generate_cli_test(nan_features 2 "frame 42 dim 7 is not finite" --features ${GEN_DATA}/features_nan.npy)
lodge_generate_cli_test(unknown_genre 2 "--genre: unknown genre 'Polka'" --features ${GEN_DATA}/features_300.npy
                        --genre Polka)
lodge_generate_cli_test(keyframe_outside nonzero "keyframe #1: frame 5000 is outside the song"
                        --features ${GEN_DATA}/features_300.npy --keyframes ${GEN_DATA}/keyframes_outside.json)
lodge_generate_cli_test(official_short_song nonzero "--compat official needs at least 1024"
                        --features ${GEN_DATA}/features_300.npy --compat official)
lodge_generate_cli_test(unknown_sampler 2 "--sampler: euler not in [{]ddim,ddpm[}]" --features ${GEN_DATA}/features_300.npy
                        --sampler euler)
lodge_generate_cli_test(no_input 2 "exactly one of a song file or --features")
lodge_generate_cli_test(missing_features_file nonzero "nope.npy" --features ${GEN_DATA}/nope.npy)
# Exports next to the motion (common/motion_export/job_outputs.h), and a clear error for a bad
# format.
set(GEN_EXTRA "-DEXPECT_FILE=${GEN_DIR}/exports/features_300.npy|${GEN_DIR}/exports/features_300.json|${GEN_DIR}/exports/features_300.bvh|${GEN_DIR}/exports/features_300_joints.npy|${GEN_DIR}/exports/features_300_joints.json")
lodge_generate_cli_test(exports 0 "wrote .*features_300.bvh" --features ${GEN_DATA}/features_300.npy
                        --export bvh,joints)
set(GEN_EXTRA "")
lodge_generate_cli_test(unknown_export 2 "--export: fbx not in [{]bvh,smplx-npz,joints[}]" --features ${GEN_DATA}/features_300.npy
                        --export bvh,fbx)
lodge_generate_cli_test(gif_without_video 2 "--gif needs --video" --features ${GEN_DATA}/features_300.npy --gif)
set(GEN_EXTRA -DEXPECT_FILE=${GEN_DIR}/song_input/battle.npy)
lodge_generate_cli_test(song_input 0 "battle.npy: 601 frames" ${LODGE_TEST_DATA_DIR}/golden/features/audio/battle.wav)
# `lodge submit --keyframes` resolves the file on the client: a bad one fails before connecting
# (the endpoint is never dialled), naming the file and the keyframe.
add_test(NAME cli.submit.bad_keyframes
  COMMAND ${CMAKE_COMMAND}
    "-DCMD=$<TARGET_FILE:lodge>|submit|${GEN_DATA}/features_300.npy|--coordinator|tcp://127.0.0.1:1|--keyframes|${GEN_DATA}/keyframes_no_frame.json"
    -DEXPECT_RC=2 "-DEXPECT_STDERR=keyframes_no_frame.json keyframe #0: give exactly one of"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/run_cli.cmake)
set_tests_properties(cli.submit.bad_keyframes PROPERTIES LABELS integration)
# --video with a song: <name>.mp4 with its audio (+ the GIF preview); ffmpeg is a dependency.
set(GEN_EXTRA "-DEXPECT_FILE=${GEN_DIR}/video/battle.npy|${GEN_DIR}/video/battle.mp4|${GEN_DIR}/video/battle.gif")
lodge_generate_cli_test(video 0 "wrote .*battle.mp4" ${LODGE_TEST_DATA_DIR}/golden/features/audio/battle.wav
                        --video --gif --width 160 --height 90)
set(GEN_EXTRA "")
