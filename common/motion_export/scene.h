// Draws one video frame of the dancing figure: a sky gradient, a perspective floor grid with
// soft contact shadows, and the 22-joint body as lit capsules (bones) and spheres (joints,
// head), depth-sorted far to near. Left limbs warm, right limbs cool, spine neutral; ankle and
// toe joints turn green while their foot-contact flag (motion dims 0..3) is on; a thin bar
// along the bottom edge shows the progress through the dance.
//
// The camera follows the dancer: it looks at a smoothed pelvis track (a centred Gaussian over
// kCameraSmoothingSeconds, computed once for the whole motion, so it neither lags nor shakes)
// from a fixed distance in front of the dancer's rest facing direction (+z), slightly above.
// Units: metres, y up (fk.h).
//
// Usage: SceneRenderer r(options, fk); for t: r.RenderFrame(t, rgb).  The renderer owns the
// canvas (allocated once); one renderer per render request, not thread-safe.
#ifndef LODGE_COMMON_MOTION_EXPORT_SCENE_H_
#define LODGE_COMMON_MOTION_EXPORT_SCENE_H_

#include <array>
#include <cstdint>
#include <vector>

#include "common/motion/fk.h"
#include "common/motion_export/raster.h"

namespace lodge::motion {

struct SceneOptions {
  int width = 960;  // pixels (even: yuv420p)
  int height = 540;
  float fov_y_degrees = 38.0f;
  float camera_distance = 4.2f;  // metres from the look-at point
  float camera_height = 1.55f;   // eye height above the floor, metres
  float look_at_height = 0.95f;
};

inline constexpr float kCameraSmoothingSeconds = 0.6f;  // Gaussian sigma of the follow camera

class SceneRenderer {
 public:
  SceneRenderer(const SceneOptions& options, const FkResult& fk);

  // Draws frame t into rgb (width * height * 3 bytes, 8-bit RGB).
  void RenderFrame(int64_t t, uint8_t* rgb);

  // Screen position (pixels) of a world point seen from frame t's camera; false if behind.
  bool Project(int64_t t, const float p[3], float* sx, float* sy) const;
  int width() const { return options_.width; }
  int height() const { return options_.height; }

 private:
  struct Camera {
    std::array<float, 3> eye, right, up, forward;
    float focal = 1;
  };
  Camera CameraAt(int64_t t) const;
  void DrawBackgroundAndFloor(const Camera& cam, int64_t t);
  void DrawFigure(const Camera& cam, int64_t t);

  SceneOptions options_;
  const FkResult& fk_;
  std::vector<std::array<float, 2>> track_;  // smoothed pelvis (x, z) per frame
  Canvas canvas_;
};

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_SCENE_H_
