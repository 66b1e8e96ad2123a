#include "image/exr_header.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include "core/error.h"

namespace murk {

namespace {

// Printable, short: names come from the file.
std::string quoted(const std::string& s) {
  std::string out;
  for (char ch : s) {
    if (out.size() >= 64) return out + "...";
    const unsigned char c = static_cast<unsigned char>(ch);
    out += c >= 0x20 && c < 0x7f ? ch : '?';
  }
  return out;
}

// Scan lines per chunk, by the compression attribute (OpenEXR's
// numLinesInBuffer); unknown ones (OpenEXR refuses them) as the largest.
int64_t linesPerChunk(int compression) {
  switch (compression) {
    case 0:
    case 1:
    case 2: return 1;  // NONE, RLE, ZIPS
    case 3:
    case 5: return 16;  // ZIP, PXR24
    case 4:
    case 6:
    case 7:
    case 8: return 32;    // PIZ, B44, B44A, DWAA
    default: return 256;  // DWAB
  }
}

class Reader {
 public:
  Reader(const std::string& path, std::ifstream& in, uint64_t size) : path_(path), in_(in), left_(size) {}
  uint64_t left() const { return left_; }
  void read(void* p, size_t n, const char* what) {
    if (n > left_) fail(path_, ": corrupt EXR header: the file ends in ", what);
    in_.read(static_cast<char*>(p), std::streamsize(n));
    if (size_t(in_.gcount()) != n) fail(path_, ": corrupt EXR header: the file ends in ", what);
    left_ -= n;
  }
  // A NUL-terminated name of at most 255 characters.
  std::string name(const char* what) {
    std::string s;
    for (;;) {
      char c;
      read(&c, 1, what);
      if (c == 0) return s;
      if (s.size() >= 255)
        fail(path_, ": corrupt EXR header: ", what, " \"", quoted(s), "\" is longer than 255 characters");
      s += c;
    }
  }
  int32_t int32(const char* what) {
    unsigned char b[4];
    read(b, 4, what);
    return int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
  }
  void skip(uint64_t n, const char* what) {
    if (n > left_) fail(path_, ": corrupt EXR header: the file ends in ", what);
    in_.seekg(std::streamoff(n), std::ios::cur);
    left_ -= n;
  }

 private:
  const std::string& path_;
  std::ifstream& in_;
  uint64_t left_;
};

int32_t le32(const std::string& v, size_t at) {
  const auto* b = reinterpret_cast<const unsigned char*>(v.data()) + at;
  return int32_t(uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24);
}

// Entries of a chlist value: name, NUL, then 16 bytes; a NUL name ends it,
// as the value's last byte (OpenEXR reads to the NUL, whatever the size).
int64_t countChannels(const std::string& path, const std::string& v) {
  int64_t n = 0;
  size_t at = 0;
  while (at < v.size() && v[at] != 0) {
    const size_t end = v.find('\0', at);
    if (end == std::string::npos || end + 1 + 16 > v.size())
      fail(path, ": corrupt EXR header: channel list entry ", n, " runs past its attribute");
    at = end + 1 + 16;
    ++n;
  }
  if (at + 1 != v.size())
    fail(path, ": corrupt EXR header: the channel list's ", v.size(), " bytes do not end with its terminator");
  return n;
}

// OpenEXR 3.1 reads an attribute of a known type by its type, not by the
// size the header gives, and sizes some allocations from its contents (a
// preview's width x height, a string vector's entries). A value whose size
// disagrees with its type would make OpenEXR read a different header from
// the one checked here (a channel list one byte longer than declared put a
// 1.8 GB attribute size in OpenEXR's path): refused. Files OpenEXR writes
// always agree.
size_t fixedSize(const std::string& type) {
  static const struct {
    const char* type;
    size_t size;
  } kFixed[] = {{"box2i", 16},      {"box2f", 16},   {"chromaticities", 32},
                {"compression", 1}, {"double", 8},   {"envmap", 1},
                {"float", 4},       {"int", 4},      {"keycode", 28},
                {"lineOrder", 1},   {"m33f", 36},    {"m33d", 72},
                {"m44f", 64},       {"m44d", 128},   {"rational", 8},
                {"tiledesc", 9},    {"timecode", 8}, {"v2i", 8},
                {"v2f", 8},         {"v2d", 16},     {"v3i", 12},
                {"v3f", 12},        {"v3d", 24},     {"deepImageState", 1}};
  for (const auto& f : kFixed)
    if (type == f.type) return f.size;
  return 0;
}

// The variable-size known types whose contents OpenEXR reads by themselves.
bool checkedVariable(const std::string& type) {
  return type == "chlist" || type == "preview" || type == "stringvector" || type == "floatvector" ||
         type == "idmanifest";
}

void checkVariable(const std::string& path, const std::string& name, const std::string& type, const std::string& v) {
  auto bad = [&](const std::string& why) {
    fail(path, ": corrupt EXR header: attribute \"", quoted(name), "\" of type ", quoted(type), ": ", why);
  };
  if (type == "chlist") {
    countChannels(path, v);
  } else if (type == "preview") {
    if (v.size() < 8) bad(strCat(v.size(), " bytes, fewer than 8"));
    const double w = double(uint32_t(le32(v, 0))), h = double(uint32_t(le32(v, 4)));
    if (8 + 4 * w * h != double(v.size())) bad(strCat(w, " x ", h, " pixels in ", v.size(), " bytes"));
  } else if (type == "stringvector") {
    size_t at = 0;
    while (at < v.size()) {
      if (at + 4 > v.size()) bad("an entry's length runs past the value");
      const int32_t n = le32(v, at);
      if (n < 0 || uint64_t(n) > v.size() - at - 4) bad(strCat("an entry of ", n, " bytes runs past the value"));
      at += 4 + size_t(n);
    }
  } else if (type == "floatvector") {
    if (v.size() % 4) bad(strCat(v.size(), " bytes, not a whole number of floats"));
  } else if (type == "idmanifest") {
    if (v.size() < 4) bad(strCat(v.size(), " bytes, fewer than 4"));
  }
  // string: read by its size; unknown types: kept as opaque bytes of it.
}

}  // namespace

std::vector<ExrPartSize> readExrHeaderSizes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};  // OpenImageIO reports it
  in.seekg(0, std::ios::end);
  const auto size = in.tellg();
  in.seekg(0);
  if (size < 8) return {};
  Reader r(path, in, uint64_t(size));
  unsigned char magic[4];
  r.read(magic, 4, "the magic number");
  if (!(magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01)) return {};
  const uint32_t version = uint32_t(r.int32("the version"));
  const bool singleTiled = version & 0x200, multipart = version & 0x1000;
  std::vector<ExrPartSize> parts;
  for (;;) {
    ExrPartSize p;
    p.tiled = singleTiled && !multipart;
    int compression = 0;
    bool any = false;
    for (;;) {
      const std::string name = r.name("an attribute name");
      if (name.empty()) break;
      any = true;
      const std::string type = r.name("an attribute type");
      const int32_t n = r.int32("an attribute size");
      if (n < 0 || uint64_t(n) > r.left())
        fail(path, ": corrupt EXR header: attribute \"", quoted(name), "\" declares ", n, " bytes, and ", r.left(),
             " are left in the file");
      const size_t fixed = fixedSize(type);
      if (fixed && size_t(n) != fixed)
        fail(path, ": corrupt EXR header: attribute \"", quoted(name), "\" of type ", quoted(type), " has ", n,
             " bytes, not ", fixed);
      const bool wanted = name == "dataWindow" || name == "channels" || name == "compression" || name == "chunkCount" ||
                          name == "tiles";
      if (!wanted && !checkedVariable(type)) {
        r.skip(uint64_t(n), "an attribute value");
        continue;
      }
      std::string v(size_t(n), '\0');  // at most what is left of the file
      r.read(v.data(), v.size(), "an attribute value");
      if (checkedVariable(type)) checkVariable(path, name, type, v);
      if (name == "dataWindow" && type == "box2i") {
        if (v.size() < 16) fail(path, ": corrupt EXR header: dataWindow has ", v.size(), " bytes, not 16");
        const int64_t x0 = le32(v, 0), y0 = le32(v, 4), x1 = le32(v, 8), y1 = le32(v, 12);
        p.width = x1 - x0 + 1;
        p.height = y1 - y0 + 1;
      } else if (name == "channels" && type == "chlist") {
        p.channels = countChannels(path, v);
      } else if (name == "compression" && type == "compression") {
        compression = static_cast<unsigned char>(v[0]);
      } else if (name == "chunkCount" && type == "int") {
        p.chunkCount = le32(v, 0);
      } else if (name == "tiles" && type == "tiledesc") {
        if (v.size() < 9) fail(path, ": corrupt EXR header: tiles has ", v.size(), " bytes, not 9");
        p.tiled = true;
        p.tileWidth = int64_t(uint32_t(le32(v, 0)));
        p.tileHeight = int64_t(uint32_t(le32(v, 4)));
        p.levelMode = static_cast<unsigned char>(v[8]) & 0xf;
      }
    }
    if (!any) break;  // the empty header that ends a multi-part file's list
    p.linesPerChunk = linesPerChunk(compression);
    parts.push_back(p);
    if (!multipart) break;
    if (parts.size() > 4096) fail(path, ": corrupt EXR header: more than 4096 parts");
  }
  return parts;
}

void checkExrHeaderSizes(const std::string& path, const std::vector<ExrPartSize>& parts, uint64_t maxValues,
                         int64_t maxSide) {
  const double limit = double(maxValues);
  for (size_t i = 0; i < parts.size(); ++i) {
    const ExrPartSize& p = parts[i];
    const std::string part = parts.size() > 1 ? strCat("EXR part ", i, " ") : std::string("EXR image ");
    if (p.width <= 0 || p.height <= 0)
      fail(path, ": ", part, "has an empty data window (", p.width, " x ", p.height, ")");
    if (p.width > maxSide || p.height > maxSide)
      fail(path, ": ", part, "of ", p.width, " x ", p.height, " pixels is larger than murk reads (", maxSide,
           " per side)");
    const double nc = double(std::max<int64_t>(p.channels, 1));
    const double w = double(p.width), h = double(p.height);
    auto refuse = [&](const char* what, double v, const char* unit = "values") {
      fail(path, ": ", part, "of ", p.width, " x ", p.height, " pixels with ", p.channels, " channels declares ", what,
           " of ", v, " ", unit, ", more than the ", maxValues, " murk reads");
    };
    if (w * h * nc > limit) refuse("an image", w * h * nc);
    if (double(p.chunkCount) > limit) refuse("a chunk offset table (chunkCount)", double(p.chunkCount), "entries");
    // Scan-line chunks (checked for tiled parts too: which one OpenEXR
    // takes a part for is its business).
    const double lines = double(std::max<int64_t>(p.linesPerChunk, 1));
    if (w * std::max(h, lines) * nc > limit) refuse("chunks", w * std::max(h, lines) * nc);
    if (!p.tiled) continue;
    const double tw = double(p.tileWidth), th = double(p.tileHeight);
    if (!(tw >= 1 && th >= 1)) fail(path, ": ", part, "has tiles of ", p.tileWidth, " x ", p.tileHeight, " pixels");
    if (tw * th * nc > limit) refuse("tiles", tw * th * nc);
    // Tiles over all levels (each an 8-byte offset), level sizes rounded up:
    // level l of an axis of n pixels has ceil(n / 2^l), for 2^l < 2n.
    auto levelsOf = [](double n) {
      int l = 1;
      while (std::ldexp(1.0, l) < 2 * n) ++l;
      return l;
    };
    auto tilesAt = [&](int lx, int ly) {
      return std::ceil(std::ceil(w / std::ldexp(1.0, lx)) / tw) * std::ceil(std::ceil(h / std::ldexp(1.0, ly)) / th);
    };
    double tiles = 0;
    if (p.levelMode == 0) {
      tiles = tilesAt(0, 0);
    } else if (p.levelMode == 1) {  // mip maps: level l is l along both axes
      for (int l = 0; l < std::max(levelsOf(w), levelsOf(h)); ++l) tiles += tilesAt(l, l);
    } else {  // rip maps (and unknown modes, as the largest)
      for (int lx = 0; lx < levelsOf(w); ++lx)
        for (int ly = 0; ly < levelsOf(h); ++ly) tiles += tilesAt(lx, ly);
    }
    if (tiles > limit) refuse("a tile offset table", tiles, "entries");
  }
}

}  // namespace murk
