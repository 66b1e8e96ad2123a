#include "geometry/geometry.h"

#include <embree3/rtcore.h>

#include <atomic>

#include "core/error.h"
#include "core/limits.h"
#include "scene/obj.h"

namespace murk {

namespace {

struct TriShape {
  std::vector<Vec3> p;  // world positions, 3 per triangle
  std::vector<Vec3> n;  // per-corner shading normals (smooth only)
  int material = -1, light = -1;
};

struct Sphere {
  Vec3 c;
  double r;
  int material;
};

void addQuad(TriShape& s, const Vec3& c, const Vec3& u, const Vec3& v) {
  // Winding (c, c+u, c+u+v), (c, c+u+v, c+v) keeps cross(u, v) as the normal.
  s.p.insert(s.p.end(), {c, c + u, c + u + v, c, c + u + v, c + v});
}

void sphereBounds(const RTCBoundsFunctionArguments* args) {
  const auto* sp = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*sp)[args->primID];
  RTCBounds* b = args->bounds_o;
  const double pad = s.r * 1e-6;
  b->lower_x = float(s.c.x - s.r - pad);
  b->lower_y = float(s.c.y - s.r - pad);
  b->lower_z = float(s.c.z - s.r - pad);
  b->upper_x = float(s.c.x + s.r + pad);
  b->upper_y = float(s.c.y + s.r + pad);
  b->upper_z = float(s.c.z + s.r + pad);
}

// Double-precision ray/sphere roots, in the stable form of Haines et al.
// ("Precision Improvements for Ray/Sphere Intersection", Ray Tracing Gems).
bool sphereRoots(const Sphere& s, const Vec3& o, const Vec3& d, double& t0, double& t1) {
  const Vec3 f = o - s.c;
  const double a = dot(d, d);
  const double b = dot(f, d);
  const double c = dot(f, f) - s.r * s.r;
  const Vec3 perp = f - d * (b / a);
  const double disc = a * (s.r * s.r - dot(perp, perp));
  if (disc < 0) return false;
  const double q = -(b + std::copysign(std::sqrt(disc), b));
  if (q == 0) {
    t0 = t1 = 0;
    return true;
  }
  t0 = q / a;
  t1 = c / q;
  if (t0 > t1) std::swap(t0, t1);
  return true;
}

void sphereIntersect(const RTCIntersectFunctionNArguments* args) {
  if (!args->valid[0]) return;
  const auto* sp = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*sp)[args->primID];
  RTCRayHit* rh = reinterpret_cast<RTCRayHit*>(args->rayhit);
  const Vec3 o(rh->ray.org_x, rh->ray.org_y, rh->ray.org_z), d(rh->ray.dir_x, rh->ray.dir_y, rh->ray.dir_z);
  double t0, t1;
  if (!sphereRoots(s, o, d, t0, t1)) return;
  double t = t0 > rh->ray.tnear ? t0 : t1;
  if (!(t > rh->ray.tnear && t < rh->ray.tfar)) return;
  const Vec3 n = (o + d * t - s.c);
  rh->ray.tfar = float(t);
  rh->hit.Ng_x = float(n.x);
  rh->hit.Ng_y = float(n.y);
  rh->hit.Ng_z = float(n.z);
  rh->hit.u = 0;
  rh->hit.v = 0;
  rh->hit.primID = args->primID;
  rh->hit.geomID = args->geomID;
  rh->hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
}

void sphereOccluded(const RTCOccludedFunctionNArguments* args) {
  if (!args->valid[0]) return;
  const auto* sp = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*sp)[args->primID];
  RTCRay* ray = reinterpret_cast<RTCRay*>(args->ray);
  const Vec3 o(ray->org_x, ray->org_y, ray->org_z), d(ray->dir_x, ray->dir_y, ray->dir_z);
  double t0, t1;
  if (!sphereRoots(s, o, d, t0, t1)) return;
  if ((t0 > ray->tnear && t0 < ray->tfar) || (t1 > ray->tnear && t1 < ray->tfar)) ray->tfar = -kInfinity;
}

}  // namespace

struct Geometry::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<TriShape> tris;  // indexed by Embree geomID (< sphereGeomId)
  std::vector<Sphere> spheres;
  unsigned sphereGeomId = RTC_INVALID_GEOMETRY_ID;
  BBox bounds;
  size_t triangles = 0;
  std::vector<BoundingSphere> shapeBounds;  // per shape, in SceneDesc order

  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

Geometry::Geometry(const SceneDesc& sd) : impl_(std::make_unique<Impl>()) {
  Impl& I = *impl_;
  for (size_t si = 0; si < sd.shapes.size(); ++si) {
    const ShapeDesc& s = sd.shapes[si];
    const std::string where = strCat(sd.sourceName, ": ", s.jsonPath);
    if (s.type == ShapeDesc::Type::Sphere) {
      I.spheres.push_back({s.center, s.radius, s.material});
      I.shapeBounds.push_back({s.center, s.radius});
      continue;
    }
    TriShape t;
    t.material = s.material;
    if (s.type == ShapeDesc::Type::Quad) {
      addQuad(t, s.corner, s.u, s.v);
    } else if (s.type == ShapeDesc::Type::Box) {
      const Vec3 lo = s.min, hi = s.max, e = hi - lo;
      const Vec3 X(e.x, 0, 0), Y(0, e.y, 0), Z(0, 0, e.z);
      // Corners and edge pairs chosen so each cross(u, v) points outwards.
      addQuad(t, lo, Y, X);      // -z
      addQuad(t, lo + Z, X, Y);  // +z
      addQuad(t, lo, Z, Y);      // -x
      addQuad(t, lo + X, Y, Z);  // +x
      addQuad(t, lo, X, Z);      // -y
      addQuad(t, lo + Y, Z, X);  // +y
    } else {
      const TriangleMesh m = loadObj(s.file, where);
      std::vector<Vec3> wp(m.positions.size());
      for (size_t i = 0; i < wp.size(); ++i) {
        wp[i] = s.transform.point(m.positions[i]);
        for (int a = 0; a < 3; ++a)
          if (!(std::abs(wp[i][a]) <= limits::kMaxCoordinate))
            fail(where, ": vertex ", i + 1, " of \"", s.file, "\" lies at ", wp[i][a], " on axis ", "xyz"[a],
                 " after the transform; coordinates must be within +-", limits::kMaxCoordinate);
      }
      std::vector<Vec3> area;
      if (s.smooth) area.assign(wp.size(), Vec3(0.0));
      t.p.reserve(3 * m.triangles.size());
      for (const auto& tri : m.triangles) {
        for (int k = 0; k < 3; ++k) t.p.push_back(wp[tri[k]]);
        if (s.smooth) {
          const Vec3 n = cross(wp[tri[1]] - wp[tri[0]], wp[tri[2]] - wp[tri[0]]);  // |n| = 2 area
          for (int k = 0; k < 3; ++k) area[tri[k]] += n;
        }
      }
      if (s.smooth) {
        t.n.reserve(3 * m.triangles.size());
        for (size_t ti = 0; ti < m.triangles.size(); ++ti)
          for (int k = 0; k < 3; ++k) {
            const int ni = m.triNormals.empty() ? -1 : m.triNormals[ti][k];
            Vec3 n = ni >= 0 ? s.transform.normal(m.normals[ni]) : area[m.triangles[ti][k]];
            const double len = length(n);
            if (len > 0) n = n / len;
            t.n.push_back(n);
          }
      }
    }
    BBox b;
    for (const Vec3& p : t.p) b.expand(p);
    I.shapeBounds.push_back({b.center(), 0.5 * length(b.diagonal())});
    I.tris.push_back(std::move(t));
  }
  for (size_t li = 0; li < sd.lights.size(); ++li) {
    const LightDesc& l = sd.lights[li];
    if (l.type != LightDesc::Type::Quad) continue;
    TriShape t;
    t.light = int(li);
    addQuad(t, l.corner, l.u, l.v);
    I.tris.push_back(std::move(t));
  }

  // No "threads=N": Embree would install a TBB global_control that caps the
  // whole process (our render threads included) at N threads.
  I.device = rtcNewDevice(nullptr);
  if (!I.device) fail("cannot create an Embree device (error ", int(rtcGetDeviceError(nullptr)), ")");
  I.scene = rtcNewScene(I.device);
  rtcSetSceneBuildQuality(I.scene, RTC_BUILD_QUALITY_HIGH);
  for (size_t gi = 0; gi < I.tris.size(); ++gi) {
    TriShape& t = I.tris[gi];
    const size_t nt = t.p.size() / 3;
    RTCGeometry g = rtcNewGeometry(I.device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* vb = static_cast<float*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), t.p.size()));
    auto* ib = static_cast<unsigned*>(
        rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nt));
    for (size_t i = 0; i < t.p.size(); ++i) {
      vb[3 * i] = float(t.p[i].x);
      vb[3 * i + 1] = float(t.p[i].y);
      vb[3 * i + 2] = float(t.p[i].z);
      ib[i] = unsigned(i);
      I.bounds.expand(t.p[i]);
    }
    I.triangles += nt;
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(I.scene, g);
    MURK_CHECK(id == gi, "unexpected Embree geometry id");
    rtcReleaseGeometry(g);
  }
  if (!I.spheres.empty()) {
    RTCGeometry g = rtcNewGeometry(I.device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, unsigned(I.spheres.size()));
    rtcSetGeometryUserData(g, &I.spheres);
    rtcSetGeometryBoundsFunction(g, sphereBounds, nullptr);
    rtcSetGeometryIntersectFunction(g, sphereIntersect);
    rtcSetGeometryOccludedFunction(g, sphereOccluded);
    rtcCommitGeometry(g);
    I.sphereGeomId = rtcAttachGeometry(I.scene, g);
    rtcReleaseGeometry(g);
    for (const auto& s : I.spheres) {
      I.bounds.expand(s.c - Vec3(s.r));
      I.bounds.expand(s.c + Vec3(s.r));
    }
  }
  rtcCommitScene(I.scene);
}

Geometry::~Geometry() = default;

bool Geometry::empty() const { return impl_->tris.empty() && impl_->spheres.empty(); }
BBox Geometry::bounds() const { return impl_->bounds; }
size_t Geometry::triangleCount() const { return impl_->triangles; }
const BoundingSphere& Geometry::shapeBounds(size_t shape) const { return impl_->shapeBounds[shape]; }

namespace {

// Embree asserts (RTCRay::valid) on origins or directions past 1.844e18 or
// non-finite, and on a NaN tfar. Scene coordinates are bounded when the
// scene is read (core/limits.h), so a ray failing this comes from a NaN in
// an integrator: it is not traced (treated as a miss) and counted.
bool traceable(const Ray& r, double tMax) {
  constexpr double kLarge = 1e18;
  for (int a = 0; a < 3; ++a)
    if (!(std::abs(r.o[a]) <= kLarge) || !(std::abs(r.d[a]) <= kLarge)) return false;
  return !std::isnan(tMax);
}

std::atomic<uint64_t> gUntraceable{0};

}  // namespace

uint64_t Geometry::untraceableRays() { return gUntraceable.load(std::memory_order_relaxed); }

bool Geometry::intersect(const Ray& r, double tMax, SurfaceHit* hit) const {
  const Impl& I = *impl_;
  if (empty()) return false;
  if (!traceable(r, tMax)) {
    gUntraceable.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = float(r.o.x);
  rh.ray.org_y = float(r.o.y);
  rh.ray.org_z = float(r.o.z);
  rh.ray.dir_x = float(r.d.x);
  rh.ray.dir_y = float(r.d.y);
  rh.ray.dir_z = float(r.d.z);
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = std::isinf(tMax) ? std::numeric_limits<float>::infinity() : float(tMax);
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.time = 0.0f;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(I.scene, &ctx, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  hit->t = rh.ray.tfar;
  if (rh.hit.geomID == I.sphereGeomId) {
    const Sphere& s = I.spheres[rh.hit.primID];
    // Recompute t in double and project onto the sphere for a tight point.
    double t0, t1;
    if (sphereRoots(s, r.o, r.d, t0, t1)) hit->t = t0 > 0 ? t0 : t1;
    hit->ng = normalize(r.at(hit->t) - s.c);
    hit->p = s.c + hit->ng * s.r;
    hit->ns = hit->ng;
    hit->material = s.material;
    hit->light = -1;
    return true;
  }
  const TriShape& t = I.tris[rh.hit.geomID];
  const size_t base = 3 * size_t(rh.hit.primID);
  const Vec3& p0 = t.p[base];
  const Vec3& p1 = t.p[base + 1];
  const Vec3& p2 = t.p[base + 2];
  hit->ng = normalize(cross(p1 - p0, p2 - p0));
  const double u = rh.hit.u, v = rh.hit.v;
  hit->p = p0 * (1 - u - v) + p1 * u + p2 * v;
  if (!t.n.empty()) {
    const Vec3 n = t.n[base] * (1 - u - v) + t.n[base + 1] * u + t.n[base + 2] * v;
    const double len = length(n);
    hit->ns = len > 0 ? n / len : hit->ng;
  } else {
    hit->ns = hit->ng;
  }
  hit->material = t.material;
  hit->light = t.light;
  return true;
}

bool Geometry::occluded(const Ray& r, double tMax) const {
  if (empty()) return false;
  if (!traceable(r, tMax)) {
    gUntraceable.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRay ray;
  ray.org_x = float(r.o.x);
  ray.org_y = float(r.o.y);
  ray.org_z = float(r.o.z);
  ray.dir_x = float(r.d.x);
  ray.dir_y = float(r.d.y);
  ray.dir_z = float(r.d.z);
  ray.tnear = 0.0f;
  ray.tfar = std::isinf(tMax) ? std::numeric_limits<float>::infinity() : float(tMax);
  ray.mask = 0xFFFFFFFFu;
  ray.time = 0.0f;
  ray.flags = 0;
  rtcOccluded1(impl_->scene, &ctx, &ray);
  return ray.tfar < 0;
}

}  // namespace murk
