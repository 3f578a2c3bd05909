#include "common/motion_export/scene.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <span>

#include "common/motion/motion.h"
#include "common/motion/skeleton.h"

namespace lodge::motion {
namespace {

using Vec3 = std::array<float, 3>;

inline Vec3 Sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline float Dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline Vec3 Normalize(const Vec3& a) {
  const float n = std::sqrt(Dot(a, a));
  return n > 0 ? Vec3{a[0] / n, a[1] / n, a[2] / n} : a;
}
inline float Smooth(float e0, float e1, float x) {
  const float t = std::clamp((x - e0) / (e1 - e0), 0.0f, 1.0f);
  return t * t * (3 - 2 * t);
}

// Palette (linear RGB).
constexpr Rgb kSkyTop = {0.020f, 0.026f, 0.060f};
constexpr Rgb kSkyHorizon = {0.16f, 0.17f, 0.25f};
constexpr Rgb kFloor = {0.085f, 0.09f, 0.11f};
constexpr Rgb kGridLine = {0.24f, 0.26f, 0.32f};
constexpr Rgb kLeftColor = {0.95f, 0.42f, 0.12f};    // warm orange
constexpr Rgb kRightColor = {0.10f, 0.55f, 0.85f};   // cool blue
constexpr Rgb kCentreColor = {0.82f, 0.82f, 0.86f};  // light grey
constexpr Rgb kJoint = {0.96f, 0.96f, 0.98f};
constexpr Rgb kContactJoint = {0.35f, 0.95f, 0.45f};  // ankle/toe with its contact flag on
constexpr Rgb kProgressBack = {0.10f, 0.11f, 0.15f};
constexpr Rgb kProgressFill = {0.85f, 0.55f, 0.20f};
constexpr int kProgressHeightPx = 4;

constexpr float kGridSpacing = 1.0f;      // metres
constexpr float kGridLineWidth = 0.015f;  // metres
constexpr float kFogStart = 6.0f, kFogEnd = 22.0f;
constexpr float kShadowRadius = 0.16f;  // metres, per shadow source at the floor
constexpr float kShadowStrength = 0.55f;
constexpr float kShadowFadeHeight = 1.2f;  // shadows vanish for sources this high
constexpr float kShadowCutoff2 = 4.0f;     // squared metres from the pelvis where shadows are drawn
constexpr float kShadowMaxQ =
    12.0f;                         // exp(-12) ~ 6e-6: skip (and avoid expf's slow underflow path)
constexpr float kPoolGain = 0.6f;  // spotlight pool: 1 + gain * exp(-d^2 * falloff)
constexpr float kPoolFalloff = 0.5f;
constexpr float kPoolCutoff2 = 25.0f;  // beyond 5 m the pool adds < 1e-5

// Radii in metres.
constexpr float kLimbRadius = 0.048f;
constexpr float kTorsoRadius = 0.08f;
constexpr float kJointRadius = 0.056f;
constexpr float kHeadRadius = 0.11f;
constexpr float kHeadLift = 0.07f;  // head sphere centre above the head joint, along neck->head

enum class Side { kLeft, kRight, kCentre };

Side SideOf(int j) {
  const std::string_view n = BodyJointNames()[j];
  if (n.rfind("left_", 0) == 0) return Side::kLeft;
  if (n.rfind("right_", 0) == 0) return Side::kRight;
  return Side::kCentre;
}

Rgb SideColor(Side s) {
  return s == Side::kLeft ? kLeftColor : s == Side::kRight ? kRightColor : kCentreColor;
}

// Floor shadow sources: pelvis, knees, ankles, toes, wrists.
constexpr int kShadowJoints[] = {0, 4, 5, 7, 8, 10, 11, 20, 21};

}  // namespace

SceneRenderer::SceneRenderer(const SceneOptions& options, const FkResult& fk)
    : options_(options), fk_(fk), canvas_(options.width, options.height) {
  // Centred Gaussian smoothing of the pelvis (x, z) track.
  const int64_t T = fk.frames;
  track_.resize(T);
  const float sigma = kCameraSmoothingSeconds * kMotionFps;
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  for (int64_t t = 0; t < T; ++t) {
    double sx = 0, sz = 0, w = 0;
    for (int k = -radius; k <= radius; ++k) {
      const int64_t u = std::clamp<int64_t>(t + k, 0, T - 1);
      const double g = std::exp(-0.5 * (k * k) / (sigma * sigma));
      sx += g * fk.joints[u * kNumBodyJoints * 3 + 0];
      sz += g * fk.joints[u * kNumBodyJoints * 3 + 2];
      w += g;
    }
    track_[t] = {static_cast<float>(sx / w), static_cast<float>(sz / w)};
  }
}

SceneRenderer::Camera SceneRenderer::CameraAt(int64_t t) const {
  Camera c;
  const Vec3 target = {track_[t][0], options_.look_at_height, track_[t][1]};
  const float horizontal =
      std::sqrt(std::max(0.0f, options_.camera_distance * options_.camera_distance -
                                   (options_.camera_height - options_.look_at_height) *
                                       (options_.camera_height - options_.look_at_height)));
  c.eye = {target[0], options_.camera_height, target[2] + horizontal};
  c.forward = Normalize(Sub(target, c.eye));
  c.right = Normalize(Cross(c.forward, Vec3{0, 1, 0}));
  c.up = Cross(c.right, c.forward);
  c.focal = 0.5f * options_.height /
            std::tan(0.5f * options_.fov_y_degrees * static_cast<float>(M_PI) / 180.0f);
  return c;
}

bool SceneRenderer::Project(int64_t t, const float p[3], float* sx, float* sy) const {
  const Camera c = CameraAt(t);
  const Vec3 d = Sub(Vec3{p[0], p[1], p[2]}, c.eye);
  const float z = Dot(d, c.forward);
  if (z <= 1e-3f) return false;
  *sx = 0.5f * options_.width + c.focal * Dot(d, c.right) / z;
  *sy = 0.5f * options_.height - c.focal * Dot(d, c.up) / z;
  return true;
}

void SceneRenderer::DrawBackgroundAndFloor(const Camera& cam, int64_t t) {
  const int W = options_.width, H = options_.height;
  const float* J = &fk_.joints[t * kNumBodyJoints * 3];
  // Shadow sources on the floor: (x, z, strength).
  // Fixed-size (no allocation per frame).
  std::array<std::array<float, 3>, std::size(kShadowJoints)> shadow_buf;
  size_t num_shadows = 0;
  for (int j : kShadowJoints) {
    const float h = std::max(0.0f, J[3 * j + 1]);
    const float s = kShadowStrength * (1.0f - Smooth(0.0f, kShadowFadeHeight, h));
    if (s > 0.01f) shadow_buf[num_shadows++] = {J[3 * j], J[3 * j + 2], s};
  }
  const auto shadows = std::span(shadow_buf.data(), num_shadows);
  const float pelvis_x = J[0], pelvis_z = J[2];
  // The camera has no roll (right is horizontal), so a pixel row has one view-ray height
  // dir.y: the sky colour, the floor distance s and the fog are per row; only the floor
  // point (fx, fz) moves, linearly, along the row.
  for (int y = 0; y < H; ++y) {
    Rgb* row = canvas_.row(y);
    const float v = (0.5f * H - (y + 0.5f)) / cam.focal;
    const Vec3 base = {cam.forward[0] + v * cam.up[0], cam.forward[1] + v * cam.up[1],
                       cam.forward[2] + v * cam.up[2]};
    const float dir_y = base[1];
    const float elev = dir_y / std::sqrt(Dot(base, base));  // at the centre column
    const float k = Smooth(-0.05f, 0.6f, elev);
    const Rgb sky = {kSkyHorizon.r + (kSkyTop.r - kSkyHorizon.r) * k,
                     kSkyHorizon.g + (kSkyTop.g - kSkyHorizon.g) * k,
                     kSkyHorizon.b + (kSkyTop.b - kSkyHorizon.b) * k};
    if (dir_y >= -1e-4f) {
      std::fill(row, row + W, sky);
      continue;
    }
    const float s = -cam.eye[1] / dir_y;
    const float fog = Smooth(kFogStart, kFogEnd, s);
    for (int x = 0; x < W; ++x) {
      const float u = (x + 0.5f - 0.5f * W) / cam.focal;
      const Vec3 dir = {base[0] + u * cam.right[0], dir_y, base[2] + u * cam.right[2]};
      const float fx = cam.eye[0] + s * dir[0], fz = cam.eye[2] + s * dir[2];
      // Footprint of one pixel on the floor (for anti-aliased grid lines).
      const float len = std::sqrt(Dot(dir, dir));
      const float footprint = s * len / cam.focal / std::max(0.05f, -dir_y / len);
      auto line = [&](float w) {
        const float d = std::fabs(w - kGridSpacing * std::floor(w / kGridSpacing + 0.5f));
        const float fw = std::max(footprint, 1e-4f);
        return std::clamp((kGridLineWidth + 0.5f * fw - d) / fw, 0.0f, 1.0f) *
               std::min(1.0f, 2.5f * kGridLineWidth / fw + 0.15f);  // thin far lines fade
      };
      const float g = std::max(line(fx), line(fz));
      Rgb c = {kFloor.r + (kGridLine.r - kFloor.r) * g, kFloor.g + (kGridLine.g - kFloor.g) * g,
               kFloor.b + (kGridLine.b - kFloor.b) * g};
      // A soft spotlight pool around the dancer, with contact shadows inside it.
      const float dpx = fx - pelvis_x, dpz = fz - pelvis_z;
      const float dist2 = dpx * dpx + dpz * dpz;
      if (dist2 < kPoolCutoff2) {
        float shade = 1.0f + kPoolGain * std::exp(-dist2 * kPoolFalloff);
        if (dist2 < kShadowCutoff2) {
          for (const auto& sh : shadows) {
            const float ex = fx - sh[0], ez = fz - sh[1];
            const float q = (ex * ex + ez * ez) * (1.0f / (kShadowRadius * kShadowRadius));
            if (q < kShadowMaxQ) shade *= 1.0f - sh[2] * std::exp(-q);
          }
        }
        c = {c.r * shade, c.g * shade, c.b * shade};
      }
      // Fog towards the horizon colour.
      row[x] = {c.r + (sky.r - c.r) * fog, c.g + (sky.g - c.g) * fog, c.b + (sky.b - c.b) * fog};
    }
  }
}

void SceneRenderer::DrawFigure(const Camera& cam, int64_t t) {
  const float* J = &fk_.joints[t * kNumBodyJoints * 3];
  struct Screen {
    float x, y, z;  // pixels, view depth (metres)
  };
  auto project = [&](const Vec3& p) {
    const Vec3 d = Sub(p, cam.eye);
    const float z = std::max(Dot(d, cam.forward), 1e-3f);
    return Screen{0.5f * options_.width + cam.focal * Dot(d, cam.right) / z,
                  0.5f * options_.height - cam.focal * Dot(d, cam.up) / z, z};
  };
  std::array<Screen, kNumBodyJoints> s;
  for (int j = 0; j < kNumBodyJoints; ++j) s[j] = project({J[3 * j], J[3 * j + 1], J[3 * j + 2]});
  // Head sphere centre: above the head joint, along neck -> head.
  const Vec3 neck = {J[36], J[37], J[38]}, head = {J[45], J[46], J[47]};
  const Vec3 up = Normalize(Sub(head, neck));
  const Screen head_c = project(
      {head[0] + kHeadLift * up[0], head[1] + kHeadLift * up[1], head[2] + kHeadLift * up[2]});

  struct Item {
    float depth;
    int kind;  // 0 bone (joint j to its parent), 1 joint sphere, 2 head
    int j;
  };
  // 21 bones + 21 joint spheres + the head; fixed-size (no allocation per frame).
  std::array<Item, 2 * kNumBodyJoints - 1> items;
  size_t n = 0;
  for (int j = 1; j < kNumBodyJoints; ++j)
    items[n++] = {0.5f * (s[j].z + s[BodyParents()[j]].z), 0, j};
  for (int j = 0; j < kNumBodyJoints; ++j)
    if (j != 15) items[n++] = {s[j].z - 0.01f, 1, j};  // just in front of its bones
  items[n++] = {head_c.z, 2, 15};
  std::sort(items.begin(), items.begin() + n,
            [](const Item& a, const Item& b) { return a.depth > b.depth; });

  const ShadeLight light;
  auto px = [&](float metres, float z) { return cam.focal * metres / z; };
  for (size_t i = 0; i < n; ++i) {
    const Item& it = items[i];
    if (it.kind == 0) {
      const int p = BodyParents()[it.j];
      const Side side = SideOf(it.j);
      const bool torso =
          side == Side::kCentre || it.j == 1 || it.j == 2 || it.j == 13 || it.j == 14;
      const float r = torso ? kTorsoRadius : kLimbRadius;
      canvas_.FillCapsule(s[p].x, s[p].y, px(r, s[p].z), s[it.j].x, s[it.j].y, px(r, s[it.j].z),
                          SideColor(side == Side::kCentre ? Side::kCentre : side), light);
    } else if (it.kind == 1) {
      // Foot contacts (motion dims 0..3) light up their joints.
      Rgb c = kJoint;
      for (int k = 0; k < kContactDims; ++k)
        if (kContactJoints[k] == it.j && fk_.contacts[t * kContactDims + k] > 0.5f)
          c = kContactJoint;
      canvas_.FillSphere(s[it.j].x, s[it.j].y, px(kJointRadius, s[it.j].z), c, light);
    } else {
      canvas_.FillSphere(head_c.x, head_c.y, px(kHeadRadius, head_c.z), kCentreColor, light);
    }
  }
}

void SceneRenderer::RenderFrame(int64_t t, uint8_t* rgb) {
  const Camera cam = CameraAt(t);
  DrawBackgroundAndFloor(cam, t);
  DrawFigure(cam, t);
  // Progress through the dance: a thin bar along the bottom edge.
  const int W = options_.width, H = options_.height;
  const int filled = fk_.frames > 1 ? static_cast<int>((W * (t + 1)) / fk_.frames) : W;
  for (int y = H - kProgressHeightPx; y < H; ++y) {
    Rgb* row = canvas_.row(y);
    for (int x = 0; x < W; ++x) row[x] = x < filled ? kProgressFill : kProgressBack;
  }
  canvas_.ToRgb8(rgb);
}

}  // namespace lodge::motion
