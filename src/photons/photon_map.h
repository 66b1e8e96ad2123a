// A sparse, VDB-indexed photon map. Photons are sorted by the cell of a
// uniform grid (cell size derived from the gather radius); an OpenVDB tree
// maps each occupied cell to its range of the sorted array, so memory and
// build time follow the occupied cells, never the bounding box. Queries are
// exact: the same neighbours as a brute-force search.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "core/math.h"

namespace murk {

// Unit vector <-> 2 x 16 bits on the octahedron (Cigolle et al. 2014, as
// pbrt-v4's OctahedralVector): ~0.005 degrees of error, 4 bytes.
uint32_t encodeOctahedral(const Vec3& n);
Vec3 decodeOctahedral(uint32_t v);

struct Photon {
  float p[3];           // position
  float power[3];       // flux, W (RGB)
  float dir[3];         // unit direction the photon was travelling when stored
  float sigma = 0;      // volume photons: luminance of sigma_s where stored (power is flux / sigma_s)
  uint32_t normal = 0;  // surface photons: geometric normal, octahedral
  Vec3 position() const { return {p[0], p[1], p[2]}; }
  RGB flux() const { return {power[0], power[1], power[2]}; }
  Vec3 direction() const { return {dir[0], dir[1], dir[2]}; }
  Vec3 surfaceNormal() const { return decodeOctahedral(normal); }
};

// Query results: photon indices with squared distances, nearest first.
struct Neighbors {
  std::vector<uint32_t> index;
  std::vector<float> dist2;
  size_t size() const { return index.size(); }
  void clear() {
    index.clear();
    dist2.clear();
  }
};

class PhotonMap {
 public:
  PhotonMap();
  ~PhotonMap();
  PhotonMap(PhotonMap&&) noexcept;
  PhotonMap& operator=(PhotonMap&&) noexcept;

  // Takes the photons (reordered by cell) and indexes them. cellSize > 0,
  // typically the gather radius. Photons with a non-finite position are
  // dropped (size() counts the rest); the order depends only on the input.
  void build(std::vector<Photon> photons, double cellSize);

  bool empty() const { return photons_.empty(); }
  size_t size() const { return photons_.size(); }
  const std::vector<Photon>& photons() const { return photons_; }
  const Photon& operator[](size_t i) const { return photons_[i]; }
  double cellSize() const { return cellSize_; }

  // The k nearest photons within maxRadius of x (fewer if fewer are there),
  // sorted by distance; equal distances by index, so ties are deterministic.
  // Thread-safe (const, no shared mutable state).
  void knn(const Vec3& x, int k, double maxRadius, Neighbors* out) const;
  // Every photon within radius r of x, sorted by distance.
  void radius(const Vec3& x, double r, Neighbors* out) const;

  size_t memoryBytes() const;
  size_t cellCount() const;  // occupied cells

 private:
  struct Index;
  std::vector<Photon> photons_;
  std::unique_ptr<Index> index_;
  double cellSize_ = 1;
};

}  // namespace murk
