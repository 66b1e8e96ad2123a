// Pinhole camera with a vertical field of view; pixel row 0 is the top.
#pragma once

#include "core/math.h"
#include "scene/scene_desc.h"

namespace murk {

class Camera {
 public:
  explicit Camera(const CameraDesc& d)
      : width_(d.width),
        height_(d.height),
        pos_(d.position),
        shutterOpen_(d.shutterOpen),
        shutterClose_(d.shutterClose) {
    forward_ = normalize(d.lookAt - d.position);
    right_ = normalize(cross(forward_, d.up));
    up_ = cross(right_, forward_);
    tanHalf_ = std::tan(0.5 * d.fov * kPi / 180.0);
    aspect_ = double(width_) / double(height_);
  }
  // (x, y) in pixel units, continuous: pixel (i, j) spans [i, i+1) x [j, j+1).
  Ray generate(double x, double y) const {
    const double sx = (2.0 * x / width_ - 1.0) * tanHalf_ * aspect_;
    const double sy = (1.0 - 2.0 * y / height_) * tanHalf_;
    return {pos_, normalize(forward_ + right_ * sx + up_ * sy)};
  }
  int width() const { return width_; }
  int height() const { return height_; }
  const Vec3& position() const { return pos_; }
  const Vec3& forward() const { return forward_; }
  // Format 1.1 motion blur: the shutter interval (both 0 without one).
  double shutterOpen() const { return shutterOpen_; }
  double shutterClose() const { return shutterClose_; }

 private:
  int width_, height_;
  Vec3 pos_, forward_, right_, up_;
  double shutterOpen_, shutterClose_;
  double tanHalf_, aspect_;
};

}  // namespace murk
