#include "common/motion_export/raster.h"

#include <algorithm>
#include <cmath>

namespace lodge::motion {
namespace {

// Width of the darker rim at the silhouette, pixels, and how dark it gets.
constexpr float kRimPixels = 1.6f;
constexpr float kRimDarkness = 0.45f;
constexpr double kGamma = 1.0 / 2.2;
constexpr int kGammaTableSize = 4096;

inline float Clamp01(float v) { return v < 0 ? 0 : (v > 1 ? 1 : v); }

// Shading of a unit normal seen in screen space (nz toward the viewer).
inline Rgb Shade(Rgb base, float nx, float ny, float nz, const ShadeLight& L) {
  const float n_dot_l = std::max(0.0f, nx * L.dir[0] + ny * L.dir[1] + nz * L.dir[2]);
  // Blinn half vector with the viewer at +z.
  float hx = L.dir[0], hy = L.dir[1], hz = L.dir[2] + 1.0f;
  const float hn = std::sqrt(hx * hx + hy * hy + hz * hz);
  hx /= hn, hy /= hn, hz /= hn;
  // Specular exponent 32 by five squarings (std::pow per pixel is the renderer's hot spot).
  float p = std::max(0.0f, nx * hx + ny * hy + nz * hz);
  for (int i = 0; i < 5; ++i) p *= p;
  const float spec = L.specular * p;
  const float k = L.ambient + L.diffuse * n_dot_l;
  return {base.r * k + spec, base.g * k + spec, base.b * k + spec};
}

// Pixel colour of a lit round surface at offset (vx, vy) from its axis, radius r.
inline Rgb RoundSurface(Rgb color, float vx, float vy, float d, float r, const ShadeLight& light) {
  const float u = std::min(d / r, 1.0f);
  const float nz = std::sqrt(std::max(0.0f, 1.0f - u * u));
  const float inv = d > 0 ? u / d : 0.0f;
  Rgb c = Shade(color, vx * inv, vy * inv, nz, light);
  const float rim = Clamp01((d - (r - kRimPixels)) / kRimPixels);
  const float k = 1.0f - kRimDarkness * rim;
  return {c.r * k, c.g * k, c.b * k};
}

}  // namespace

Canvas::Canvas(int width, int height)
    : width_(width), height_(height), pixels_(static_cast<size_t>(width) * height) {}

void Canvas::Blend(int x, int y, Rgb c, float a) {
  if (x < 0 || y < 0 || x >= width_ || y >= height_ || a <= 0) return;
  Rgb& p = pixels_[static_cast<size_t>(y) * width_ + x];
  a = std::min(a, 1.0f);
  p.r += (c.r - p.r) * a;
  p.g += (c.g - p.g) * a;
  p.b += (c.b - p.b) * a;
}

void Canvas::FillCapsule(float x0, float y0, float r0, float x1, float y1, float r1, Rgb color,
                         const ShadeLight& light) {
  const int xa = std::max(0, static_cast<int>(std::floor(std::min(x0 - r0, x1 - r1))) - 1);
  const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(std::max(x0 + r0, x1 + r1))) + 1);
  const int ya = std::max(0, static_cast<int>(std::floor(std::min(y0 - r0, y1 - r1))) - 1);
  const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(std::max(y0 + r0, y1 + r1))) + 1);
  const float dx = x1 - x0, dy = y1 - y0;
  const float len2 = dx * dx + dy * dy;
  for (int y = ya; y <= yb; ++y) {
    for (int x = xa; x <= xb; ++x) {
      const float px = x + 0.5f - x0, py = y + 0.5f - y0;
      const float t = len2 > 0 ? Clamp01((px * dx + py * dy) / len2) : 0.0f;
      const float vx = px - t * dx, vy = py - t * dy;
      const float d = std::sqrt(vx * vx + vy * vy);
      const float r = r0 + (r1 - r0) * t;
      const float a = Clamp01(r - d + 0.5f);
      if (a <= 0) continue;
      Blend(x, y, RoundSurface(color, vx, vy, d, r, light), a);
    }
  }
}

void Canvas::FillSphere(float cx, float cy, float r, Rgb color, const ShadeLight& light) {
  const int xa = std::max(0, static_cast<int>(std::floor(cx - r)) - 1);
  const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(cx + r)) + 1);
  const int ya = std::max(0, static_cast<int>(std::floor(cy - r)) - 1);
  const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(cy + r)) + 1);
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      const float vx = x + 0.5f - cx, vy = y + 0.5f - cy;
      const float d = std::sqrt(vx * vx + vy * vy);
      const float a = Clamp01(r - d + 0.5f);
      if (a > 0) Blend(x, y, RoundSurface(color, vx, vy, d, r, light), a);
    }
}

void Canvas::FillDisc(float cx, float cy, float r, Rgb color, float alpha, float soft) {
  const int xa = std::max(0, static_cast<int>(std::floor(cx - r - soft)));
  const int xb = std::min(width_ - 1, static_cast<int>(std::ceil(cx + r + soft)));
  const int ya = std::max(0, static_cast<int>(std::floor(cy - r - soft)));
  const int yb = std::min(height_ - 1, static_cast<int>(std::ceil(cy + r + soft)));
  for (int y = ya; y <= yb; ++y)
    for (int x = xa; x <= xb; ++x) {
      const float vx = x + 0.5f - cx, vy = y + 0.5f - cy;
      const float d = std::sqrt(vx * vx + vy * vy);
      Blend(x, y, color, alpha * Clamp01((r - d) / soft + 0.5f));
    }
}

namespace {
// Linear [0, 1] -> gamma-encoded 8-bit, tabulated (an immutable table, built once).
const std::vector<uint8_t>& GammaTable() {
  static const std::vector<uint8_t> kTable = [] {
    std::vector<uint8_t> t(kGammaTableSize + 1);
    for (int i = 0; i <= kGammaTableSize; ++i)
      t[i] =
          static_cast<uint8_t>(std::lround(255.0 * std::pow(double(i) / kGammaTableSize, kGamma)));
    return t;
  }();
  return kTable;
}
}  // namespace

void Canvas::ToRgb8(uint8_t* out) const {
  const std::vector<uint8_t>& g = GammaTable();
  auto enc = [&](float v) { return g[static_cast<int>(Clamp01(v) * kGammaTableSize + 0.5f)]; };
  for (size_t i = 0; i < pixels_.size(); ++i) {
    const Rgb& p = pixels_[i];
    out[3 * i + 0] = enc(p.r);
    out[3 * i + 1] = enc(p.g);
    out[3 * i + 2] = enc(p.b);
  }
}

}  // namespace lodge::motion
