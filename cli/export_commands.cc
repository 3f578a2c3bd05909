// `lodge export` and `lodge render`: a (T, 139) motion file to BVH / SMPL-X npz / joints, or to
// a video with the song (common/motion). The skeleton comes from --skeleton (a rest-joints
// .npy, e.g. the user's smplx_neu_J_1.npy), else from --model (the bundle's
// skeleton.rest_joints), else the documented default skeleton (skeleton.h), with a warning.
#include <memory>
#include <string>

#include "cli/command.h"
#include "cli/skeleton_flags.h"
#include "common/base/logging.h"
#include "common/bundle/bundle.h"
#include "common/motion/export.h"
#include "common/motion/motion.h"
#include "common/motion/skeleton.h"
#include "common/motion/video.h"

namespace lodge::cli {

void RegisterExportCommands(CLI::App& app) {
  // ---- lodge export ----
  auto* ex = app.add_subcommand("export", "export a motion (T,139) .npy as BVH, SMPL-X npz or joints");
  struct ExportArgs {
    std::string motion, format, output;
    SkeletonFlags skeleton;
  };
  auto ea = std::make_shared<ExportArgs>();
  ex->add_option("motion", ea->motion, "motion .npy, shape (T,139)")->required();
  ex->add_option("--format", ea->format,
                 "bvh (centimetres, ZYX Euler, 30 fps) | smplx-npz (transl, global_orient, body_pose, "
                 "betas, mocap_framerate) | joints (T,22,3 metres y-up: .npy + .json)")
      ->required();
  ex->add_option("-o,--output", ea->output, "output file")->required();
  AddSkeletonFlags(ex, &ea->skeleton);
  ex->callback([ea] {
    auto format = motion::ParseExportFormat(ea->format);
    if (!format.ok()) Fail("export", format.status());
    auto m = motion::LoadMotionNpy(ea->motion);
    if (!m.ok()) Fail("export", m.status());
    auto skel = ResolveSkeleton(ea->skeleton);
    if (!skel.ok()) Fail("export", skel.status());
    auto files = motion::ExportMotion(*format, ea->output, *skel, *m);
    if (!files.ok()) Fail("export", files.status());
    for (const auto& f : *files) std::printf("%s\n", f.c_str());
  });

  // ---- lodge render ----
  auto* rd = app.add_subcommand("render", "render a motion (T,139) .npy to an H.264 video with the song");
  struct RenderArgs {
    std::string motion, output, audio, ffmpeg = "ffmpeg";
    bool gif = false;
    int width = 960, height = 540;
    SkeletonFlags skeleton;
  };
  auto ra = std::make_shared<RenderArgs>();
  rd->add_option("motion", ra->motion, "motion .npy, shape (T,139)")->required();
  rd->add_option("-o,--output", ra->output, "output .mp4")->required();
  rd->add_option("--audio", ra->audio, "song to mux in (any format ffmpeg reads; padded/trimmed to the motion)");
  rd->add_flag("--gif", ra->gif, "also write a small looping GIF preview next to the video (.gif)");
  rd->add_option("--width", ra->width, "frame width (even)")->capture_default_str();
  rd->add_option("--height", ra->height, "frame height (even)")->capture_default_str();
  rd->add_option("--ffmpeg", ra->ffmpeg, "ffmpeg executable")->capture_default_str();
  AddSkeletonFlags(rd, &ra->skeleton);
  rd->callback([ra] {
    auto m = motion::LoadMotionNpy(ra->motion);
    if (!m.ok()) Fail("render", m.status());
    auto skel = ResolveSkeleton(ra->skeleton);
    if (!skel.ok()) Fail("render", skel.status());
    motion::RenderOptions o;
    o.scene.width = ra->width;
    o.scene.height = ra->height;
    o.audio_path = ra->audio;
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
