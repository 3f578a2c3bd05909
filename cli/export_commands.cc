// `lodge export` and `lodge render`: a (T, 139) motion file to BVH / SMPL-X npz / joints, or to
// a video with the song (common/motion). The skeleton comes from --skeleton (a rest-joints
// .npy, e.g. the user's smplx_neu_J_1.npy), else from -m/--model (the
// bundle's skeleton.rest_joints), else the built-in default skeleton, with a warning.
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "cli/skeleton_flags.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"
#include "common/motion_export/export.h"
#include "common/motion_export/video.h"

namespace lodge::cli {

namespace {

// The export formats, for `lodge export --help` (docs/exports.md has the import recipes).
constexpr const char* kExportFormatsHelp = R"(Formats:
  bvh        one skeleton, 22 joints, centimetres, ZYX Euler channels, 30 fps, y up.
             Blender (a blender.org build): File > Import > Motion Capture (.bvh),
             Scale 0.01, tick "Update Scene FPS" and "Update Scene Duration",
             Forward -Z, Up Y.
  smplx-npz  SMPL-X parameters: transl (T,3), global_orient (T,3), body_pose (T,63),
             betas (1,10), gender 'neutral', surface_model_type 'smplx', mocap_framerate 30,
             and the AMASS keys poses (T,165), trans (T,3), mocap_frame_rate 30.
             --up z writes it z-up (AMASS); the default is y-up (SMPL-X's own frame).
  joints     world joint positions (T,22,3) float32, metres, y up: OUT.npy, and OUT.json
             for web viewers (joint names, parents, frames, foot contacts).
Recipes for Blender, the smplx package and AMASS tools: docs/exports.md.)";

}  // namespace

void RegisterExportCommands(CLI::App& app) {
  // ---- lodge export ----
  auto* ex =
      app.add_subcommand("export", "export a motion (T,139) .npy as BVH, SMPL-X npz or joints");
  ex->group(kCommandsLocal);
  ex->footer(kExportFormatsHelp);
  struct ExportArgs {
    std::string motion, format, output;
    std::string up = motion::UpAxisName(motion::ExportOptions().up);
    SkeletonFlags skeleton;
  };
  auto ea = std::make_shared<ExportArgs>();
  ex->add_option("motion", ea->motion, "motion .npy, shape (T,139)")
      ->required()
      ->group(kGroupInput);
  ex->add_option("--format", ea->format, "export format (see Formats below)")
      ->required()
      ->check(ExportFormatValidator())
      ->group(kGroupOutputs);
  ex->add_option("-o,--output", ea->output, "output file")->required()->group(kGroupOutputs);
  AddUpAxisFlag(ex, &ea->up);
  AddSkeletonFlags(ex, &ea->skeleton);
  ex->callback([ea] {
    auto format = motion::ParseExportFormat(ea->format);
    if (!format.ok()) Fail("export", format.status());
    motion::ExportOptions options;
    auto up = motion::ParseUpAxis(ea->up);
    if (!up.ok()) Fail("export", up.status());
    options.up = *up;
    auto m = motion::LoadMotionNpy(ea->motion);
    if (!m.ok()) Fail("export", m.status());
    WarnAboutMotion(*m, ea->motion);
    auto skel = ResolveSkeleton(ea->skeleton);
    if (!skel.ok()) Fail("export", skel.status());
    auto files = motion::ExportMotion(*format, ea->output, *skel, *m, options);
    if (!files.ok()) Fail("export", files.status());
    for (const auto& f : *files) std::printf("%s\n", f.c_str());
  });

  // ---- lodge render ----
  auto* rd =
      app.add_subcommand("render", "render a motion (T,139) .npy to an H.264 video with the song");
  rd->group(kCommandsLocal);
  struct RenderArgs {
    std::string motion, output, song, ffmpeg = motion::RenderOptions().ffmpeg;
    bool gif = false;
    int width = motion::SceneOptions().width, height = motion::SceneOptions().height;
    SkeletonFlags skeleton;
  };
  auto ra = std::make_shared<RenderArgs>();
  rd->add_option("motion", ra->motion, "motion .npy, shape (T,139)")
      ->required()
      ->group(kGroupInput);
  rd->add_option("--song", ra->song,
                 "song to mux in (any format ffmpeg reads; padded/trimmed to the motion)")
      ->group(kGroupInput);
  AddDeprecatedAlias(rd, "--audio", "--song", &ra->song);
  rd->add_option("-o,--output", ra->output, "output .mp4")->required()->group(kGroupOutputs);
  rd->add_flag("--gif", ra->gif, "also write a small looping GIF preview next to the video (.gif)")
      ->group(kGroupOutputs);
  rd->add_option("--width", ra->width, "frame width (even)")
      ->capture_default_str()
      ->check(CLI::Range(2, 7680))
      ->group(kGroupOutputs);
  rd->add_option("--height", ra->height, "frame height (even)")
      ->capture_default_str()
      ->check(CLI::Range(2, 4320))
      ->group(kGroupOutputs);
  rd->add_option("--ffmpeg", ra->ffmpeg, "ffmpeg executable (a name on PATH or a path)")
      ->capture_default_str()
      ->group(kGroupOutputs);
  AddSkeletonFlags(rd, &ra->skeleton);
  rd->callback([ra] {
    auto m = motion::LoadMotionNpy(ra->motion);
    if (!m.ok()) Fail("render", m.status());
    WarnAboutMotion(*m, ra->motion);
    auto skel = ResolveSkeleton(ra->skeleton);
    if (!skel.ok()) Fail("render", skel.status());
    motion::RenderOptions o;
    o.scene.width = ra->width;
    o.scene.height = ra->height;
    o.audio_path = ra->song;
    o.ffmpeg = ra->ffmpeg;
    if (ra->gif) {
      const std::string& out = ra->output;
      const size_t dot = out.rfind('.');
      const size_t slash = out.rfind('/');
      const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
      o.gif_path = (has_ext ? out.substr(0, dot) : out) + ".gif";
    }
    const Status s = motion::RenderVideo(*skel, *m, ra->output, o);
    if (!s.ok()) Fail("render", s);
    std::printf("%s\n", ra->output.c_str());
    if (!o.gif_path.empty()) std::printf("%s\n", o.gif_path.c_str());
  });
}

}  // namespace lodge::cli
