lodge_test(NAME motion_test
  SOURCES rotation_test.cc fk_test.cc bvh_test.cc bvh_reader.cc export_test.cc render_test.cc job_outputs_test.cc
          motion_checks_test.cc
  LIBS lodge::motion_export nlohmann_json::nlohmann_json
  LABELS unit)

# Encodes real videos with ffmpeg and probes them (a few seconds).
lodge_test(NAME motion_video_integration_test
  SOURCES video_integration_test.cc
  LIBS lodge::motion_export nlohmann_json::nlohmann_json
  LABELS integration)

# `lodge export` / `lodge render` from the command line: success, and bad input giving a clear
# message and a non-zero exit.
set(_motion_data "${LODGE_TEST_DATA_DIR}/motion")
set(_motion_out "${CMAKE_CURRENT_BINARY_DIR}/cli_out")
file(MAKE_DIRECTORY "${_motion_out}")
# tests/util/expect_exit.sh: the exit code AND the message; --writes files are removed first.
set(_expect "${PROJECT_SOURCE_DIR}/tests/util/expect_exit.sh")
add_test(NAME motion.cli.export_bvh
  COMMAND ${_expect} 0 "dance.bvh" --writes "${_motion_out}/dance.bvh"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format bvh -o "${_motion_out}/dance.bvh")
add_test(NAME motion.cli.export_with_skeleton_file
  COMMAND ${_expect} 0 "j.json" --writes "${_motion_out}/j.npy" --writes "${_motion_out}/j.json"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format joints -o "${_motion_out}/j.npy"
          --skeleton "${LODGE_TEST_DATA_DIR}/golden/fk/rest_joints.npy")
# Bad input: the exit code (2 usage / bad input, 1 failure; cli/command.h) and the message.
add_test(NAME motion.cli.export_wrong_shape_fails
  COMMAND ${_expect} 2 "shape \\(T, 139\\).*got \\(10, 138\\)"
          $<TARGET_FILE:lodge> export "${_motion_data}/bad_shape_10x138.npy" --format bvh -o "${_motion_out}/x.bvh")
add_test(NAME motion.cli.export_nan_fails
  COMMAND ${_expect} 2 "non-finite value \\(nan\\) at frame 3, dim 20"
          $<TARGET_FILE:lodge> export "${_motion_data}/nan_rotation.npy" --format smplx-npz -o "${_motion_out}/x.npz")
add_test(NAME motion.cli.export_unwritable_fails
  COMMAND ${_expect} 1 "/nonexistent-dir/x.npz"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format smplx-npz -o /nonexistent-dir/x.npz)
add_test(NAME motion.cli.export_bad_format_fails
  COMMAND ${_expect} 2 "lodge export: --format: fbx not in \\{bvh,smplx-npz,joints\\}"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format fbx -o "${_motion_out}/x.fbx")
add_test(NAME motion.cli.export_bad_skeleton_fails
  COMMAND ${_expect} 2 "--skeleton: .*rest joints must have shape"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format bvh -o "${_motion_out}/y.bvh"
          --skeleton "${_motion_data}/bad_shape_10x138.npy")
add_test(NAME motion.cli.render_nan_fails
  COMMAND ${_expect} 2 "non-finite value"
          $<TARGET_FILE:lodge> render "${_motion_data}/nan_rotation.npy" -o "${_motion_out}/x.mp4")
add_test(NAME motion.cli.render_missing_audio_fails
  COMMAND ${_expect} 1 "lodge render: song .*none.wav: no such file"
          $<TARGET_FILE:lodge> render "${_motion_data}/dance_104.npy" -o "${_motion_out}/x.mp4"
          --song "${_motion_out}/none.wav")
add_test(NAME motion.cli.render_no_ffmpeg_fails
  COMMAND ${_expect} 1 "lodge-no-such-ffmpeg' not found"
          $<TARGET_FILE:lodge> render "${_motion_data}/dance_104.npy" -o "${_motion_out}/x.mp4"
          --ffmpeg lodge-no-such-ffmpeg)
add_test(NAME motion.cli.render_unwritable_fails
  COMMAND ${_expect} 1 "/nonexistent-dir/x.mp4"
          $<TARGET_FILE:lodge> render "${_motion_data}/dance_104.npy" -o /nonexistent-dir/x.mp4)
set_tests_properties(motion.cli.export_bvh motion.cli.export_with_skeleton_file
  motion.cli.export_wrong_shape_fails motion.cli.export_nan_fails motion.cli.export_unwritable_fails
  motion.cli.export_bad_format_fails motion.cli.export_bad_skeleton_fails motion.cli.render_nan_fails
  motion.cli.render_missing_audio_fails motion.cli.render_no_ffmpeg_fails
  motion.cli.render_unwritable_fails PROPERTIES LABELS unit)

# `lodge render` end to end with a generated song (integration: runs ffmpeg).
add_test(NAME motion.cli.render_with_audio_and_gif
  COMMAND sh -c "rm -f \"$1/song.wav\" \"$1/dance.mp4\" \"$1/dance.gif\" && ffmpeg -hide_banner -loglevel error -y -f lavfi -i sine=frequency=440:duration=2 \"$1/song.wav\" && \"$2\" render \"$3\" --song \"$1/song.wav\" --gif --width 160 --height 90 -o \"$1/dance.mp4\" && test -s \"$1/dance.mp4\" && test -s \"$1/dance.gif\""
          sh "${_motion_out}" $<TARGET_FILE:lodge> "${_motion_data}/dance_104.npy")
set_tests_properties(motion.cli.render_with_audio_and_gif PROPERTIES LABELS integration)

# --model: a bundle converted with --skeleton gives exactly the joints of --skeleton itself;
# a bundle without a skeleton falls back to the default (with a warning).
set(_golden "${LODGE_TEST_DATA_DIR}/golden")
add_test(NAME motion.cli.export_skeleton_from_bundle
  COMMAND sh -c "set -e; rm -f \"$1/skel.safetensors\" \"$1\"/from_*.npy; \"$2\" convert --global \"$3/tiny_global/epoch=2999.ckpt\" --local \"$3/tiny_local/epoch=299.ckpt\" --normalizer \"$3/normalizer/Normalizer.pth\" --skeleton \"$3/fk/rest_joints.npy\" -o \"$1/skel.safetensors\" >/dev/null; \"$2\" export \"$4\" --format joints --model \"$1/skel.safetensors\" -o \"$1/from_model.npy\" >/dev/null; \"$2\" export \"$4\" --format joints --skeleton \"$3/fk/rest_joints.npy\" -o \"$1/from_npy.npy\" >/dev/null; cmp \"$1/from_model.npy\" \"$1/from_npy.npy\"; \"$2\" export \"$4\" --format joints -o \"$1/from_default.npy\" >/dev/null 2>&1; ! cmp -s \"$1/from_model.npy\" \"$1/from_default.npy\""
          sh "${_motion_out}" $<TARGET_FILE:lodge> "${_golden}" "${_motion_data}/dance_104.npy")
add_test(NAME motion.cli.export_missing_model_fails
  COMMAND ${_expect} 1 "--model"
          $<TARGET_FILE:lodge> export "${_motion_data}/dance_104.npy" --format bvh -o "${_motion_out}/z.bvh"
          --model "${_motion_out}/no-such-bundle.safetensors")
set_tests_properties(motion.cli.export_skeleton_from_bundle motion.cli.export_missing_model_fails
  PROPERTIES LABELS unit)

# The smplx-npz file against the contract of smplx / AMASS readers (numpy: Debian's
# /usr/bin/python3 with python3-numpy, as export_test), and, where the `smplx` package or
# AMASS's human_body_prior is importable (neither is in Debian: PYTHONPATH=their sources, with
# python3-torch), the smplx call / AMASS's BodyModel itself with a stand-in model: SKIPPED
# (exit 77) otherwise.
foreach(_mode contract smplx amass)
  add_test(NAME motion.smplx_npz.${_mode}
    COMMAND /usr/bin/python3 "${CMAKE_CURRENT_SOURCE_DIR}/smplx_npz_contract.py" ${_mode} $<TARGET_FILE:lodge>
            "${_motion_data}/dance_104.npy" "${_golden}/fk/rest_joints.npy" "${_motion_out}/smplx_${_mode}")
  set_tests_properties(motion.smplx_npz.${_mode} PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
endforeach()
