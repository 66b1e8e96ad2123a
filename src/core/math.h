// Small vector algebra shared by every subsystem. Doubles throughout the
// renderer's arithmetic; floats only where data is stored in bulk.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace murk {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInvPi = 1.0 / kPi;
constexpr double kInv4Pi = 1.0 / (4.0 * kPi);
constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct Vec3 {
  double x = 0, y = 0, z = 0;
  constexpr Vec3() = default;
  constexpr Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}
  constexpr explicit Vec3(double v) : x(v), y(v), z(v) {}
  double operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
  double& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  Vec3 operator-() const { return {-x, -y, -z}; }
  Vec3& operator+=(const Vec3& b) {
    x += b.x;
    y += b.y;
    z += b.z;
    return *this;
  }
  Vec3& operator-=(const Vec3& b) {
    x -= b.x;
    y -= b.y;
    z -= b.z;
    return *this;
  }
  Vec3& operator*=(double s) {
    x *= s;
    y *= s;
    z *= s;
    return *this;
  }
};

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(const Vec3& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3 operator*(double s, const Vec3& a) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3 operator/(const Vec3& a, double s) { return a * (1.0 / s); }
inline Vec3 mul(const Vec3& a, const Vec3& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double length(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline double length2(const Vec3& a) { return dot(a, a); }
inline Vec3 normalize(const Vec3& a) { return a / length(a); }
inline Vec3 vmin(const Vec3& a, const Vec3& b) { return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)}; }
inline Vec3 vmax(const Vec3& a, const Vec3& b) { return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)}; }
inline bool isFinite(const Vec3& a) { return std::isfinite(a.x) && std::isfinite(a.y) && std::isfinite(a.z); }

// Linear RGB radiometric quantity (radiance, throughput, coefficients).
struct RGB {
  double r = 0, g = 0, b = 0;
  constexpr RGB() = default;
  constexpr RGB(double r_, double g_, double b_) : r(r_), g(g_), b(b_) {}
  constexpr explicit RGB(double v) : r(v), g(v), b(v) {}
  double operator[](int i) const { return i == 0 ? r : (i == 1 ? g : b); }
  double& operator[](int i) { return i == 0 ? r : (i == 1 ? g : b); }
  RGB& operator+=(const RGB& o) {
    r += o.r;
    g += o.g;
    b += o.b;
    return *this;
  }
  RGB& operator*=(const RGB& o) {
    r *= o.r;
    g *= o.g;
    b *= o.b;
    return *this;
  }
  RGB& operator*=(double s) {
    r *= s;
    g *= s;
    b *= s;
    return *this;
  }
  double maxComponent() const { return std::max(r, std::max(g, b)); }
  double minComponent() const { return std::min(r, std::min(g, b)); }
  double average() const { return (r + g + b) / 3.0; }
  double luminance() const { return 0.2126 * r + 0.7152 * g + 0.0722 * b; }
  bool isBlack() const { return r == 0 && g == 0 && b == 0; }
  bool isFinite() const { return std::isfinite(r) && std::isfinite(g) && std::isfinite(b); }
};
inline RGB operator+(const RGB& a, const RGB& b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
inline RGB operator-(const RGB& a, const RGB& b) { return {a.r - b.r, a.g - b.g, a.b - b.b}; }
inline RGB operator*(const RGB& a, const RGB& b) { return {a.r * b.r, a.g * b.g, a.b * b.b}; }
inline RGB operator*(const RGB& a, double s) { return {a.r * s, a.g * s, a.b * s}; }
inline RGB operator*(double s, const RGB& a) { return {a.r * s, a.g * s, a.b * s}; }
inline RGB operator/(const RGB& a, double s) { return a * (1.0 / s); }
inline RGB operator/(const RGB& a, const RGB& b) {
  return {b.r != 0 ? a.r / b.r : 0, b.g != 0 ? a.g / b.g : 0, b.b != 0 ? a.b / b.b : 0};
}
inline RGB exp(const RGB& a) { return {std::exp(a.r), std::exp(a.g), std::exp(a.b)}; }

struct Ray {
  Vec3 o, d;  // d is unit length unless stated otherwise
  Vec3 at(double t) const { return o + d * t; }
};

// Orthonormal basis around a unit normal (Duff et al. 2017, "Building an
// Orthonormal Basis, Revisited").
struct Frame {
  Vec3 s, t, n;
  Frame() : s(1, 0, 0), t(0, 1, 0), n(0, 0, 1) {}
  explicit Frame(const Vec3& nn) : n(nn) {
    const double sign = std::copysign(1.0, n.z);
    const double a = -1.0 / (sign + n.z);
    const double b = n.x * n.y * a;
    s = Vec3(1 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    t = Vec3(b, sign + n.y * n.y * a, -n.y);
  }
  Vec3 toLocal(const Vec3& v) const { return {dot(v, s), dot(v, t), dot(v, n)}; }
  Vec3 toWorld(const Vec3& v) const { return s * v.x + t * v.y + n * v.z; }
};

struct BBox {
  Vec3 lo{kInfinity, kInfinity, kInfinity};
  Vec3 hi{-kInfinity, -kInfinity, -kInfinity};
  bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
  void expand(const Vec3& p) {
    lo = vmin(lo, p);
    hi = vmax(hi, p);
  }
  void expand(const BBox& b) {
    lo = vmin(lo, b.lo);
    hi = vmax(hi, b.hi);
  }
  Vec3 center() const { return (lo + hi) * 0.5; }
  Vec3 diagonal() const { return hi - lo; }
  // Slab test; returns false when the ray misses [tmin, tmax].
  bool intersect(const Ray& r, double& t0, double& t1) const {
    for (int a = 0; a < 3; ++a) {
      const double inv = 1.0 / r.d[a];
      double tn = (lo[a] - r.o[a]) * inv, tf = (hi[a] - r.o[a]) * inv;
      if (tn > tf) std::swap(tn, tf);
      if (std::isnan(tn)) tn = -kInfinity;  // ray parallel and on the slab face
      if (std::isnan(tf)) tf = kInfinity;
      t0 = std::max(t0, tn);
      t1 = std::min(t1, tf);
      if (t0 > t1) return false;
    }
    return true;
  }
};

// Affine transform of points and vectors; m is row-major 3x4 (column vectors).
struct Affine {
  double m[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
  Vec3 point(const Vec3& p) const {
    return {m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3],
            m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3],
            m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3]};
  }
  Vec3 vector(const Vec3& v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  // Applies the inverse transpose of the linear part (for normals).
  Vec3 normal(const Vec3& n) const { return inverse().transposedVector(n); }
  Vec3 transposedVector(const Vec3& v) const {
    return {m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z, m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z};
  }
  double determinant() const {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  }
  Affine inverse() const {
    Affine r;
    const double det = determinant();
    const double id = 1.0 / det;
    r.m[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * id;
    r.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * id;
    r.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * id;
    r.m[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * id;
    r.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * id;
    r.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * id;
    r.m[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * id;
    r.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * id;
    r.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * id;
    for (int i = 0; i < 3; ++i) r.m[i][3] = -(r.m[i][0] * m[0][3] + r.m[i][1] * m[1][3] + r.m[i][2] * m[2][3]);
    return r;
  }
  // this * b: apply b first.
  Affine operator*(const Affine& b) const {
    Affine r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        double s = (j == 3) ? m[i][3] : 0.0;
        for (int k = 0; k < 3; ++k) s += m[i][k] * b.m[k][j];
        r.m[i][j] = s;
      }
    return r;
  }
};

// A ball: bounds of a shape (geometry), targets of aimed photon emission and
// the scene's extent that lights at infinity cover (lights).
struct BoundingSphere {
  Vec3 center;
  double radius = 0;
};

inline double sqr(double x) { return x * x; }
inline double clamp(double x, double lo, double hi) { return std::min(hi, std::max(lo, x)); }
inline double safeSqrt(double x) { return std::sqrt(std::max(0.0, x)); }

}  // namespace murk
