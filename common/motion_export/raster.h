// A small CPU software rasteriser for the dance video (no display, no GPU): a linear-RGB float
// canvas with anti-aliased, shaded primitives drawn by per-pixel coverage (painter's order is
// the caller's job). Hand-written because the Debian drawing libraries (cairo, ...) would
// add a large dependency for three primitives; each primitive is a signed-distance test over
// its bounding box, so the cost is proportional to the pixels it covers.
//
// Coordinates are pixels, origin top-left, y down; colours are RGB in [0, 1].
// Thread safety: a Canvas is mutable per-request state (one per render); not shared.
#ifndef LODGE_COMMON_MOTION_EXPORT_RASTER_H_
#define LODGE_COMMON_MOTION_EXPORT_RASTER_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lodge::motion {

struct Rgb {
  float r = 0, g = 0, b = 0;
};

// Light for the "sphere/capsule" shading, in screen space (x right, y down, z toward viewer).
struct ShadeLight {
  float dir[3] = {-0.45f, -0.6f, 0.66f};  // upper left, in front
  float ambient = 0.38f;
  float diffuse = 0.62f;
  float specular = 0.35f;  // Blinn-Phong highlight, exponent 32
};

class Canvas {
 public:
  Canvas(int width, int height);
  int width() const { return width_; }
  int height() const { return height_; }

  Rgb* row(int y) { return &pixels_[static_cast<size_t>(y) * width_]; }
  void Set(int x, int y, Rgb c) { pixels_[static_cast<size_t>(y) * width_ + x] = c; }
  // c over the pixel with coverage a in [0, 1].
  void Blend(int x, int y, Rgb c, float a);

  // A capsule from (x0, y0, radius r0) to (x1, y1, r1) (a cone with round ends), shaded as a
  // lit tube with a thin darker rim.
  void FillCapsule(float x0, float y0, float r0, float x1, float y1, float r1, Rgb color,
                   const ShadeLight& light);
  // A lit sphere (disc) with a rim.
  void FillSphere(float cx, float cy, float r, Rgb color, const ShadeLight& light);
  // A soft, unshaded disc (alpha falls off over `soft` pixels), e.g. for highlights.
  void FillDisc(float cx, float cy, float r, Rgb color, float alpha, float soft = 1.0f);

  // sRGB-ish gamma (1/2.2) to 8-bit interleaved RGB (width * height * 3 bytes).
  void ToRgb8(uint8_t* out) const;

 private:
  int width_, height_;
  std::vector<Rgb> pixels_;
};

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_RASTER_H_
