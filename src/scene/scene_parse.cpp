// Scene file -> SceneDesc: strict JSON, --set overrides, then validation of
// every block against the scene format (docs/scene-format.md). Every error
// reads "<source>: <json.path>: <what was expected>, got <what was found>".
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/byte_size.h"
#include "core/error.h"
#include "core/limits.h"
#include "scene/json_reader.h"
#include "scene/scene_desc.h"
#include "scene/validate_limits.h"

namespace murk {
namespace {

namespace fs = std::filesystem;

// ordered_json keeps the file's key order, so effectiveJson reads like the input.
using Json = nlohmann::ordered_json;

// ---------------------------------------------------------------------------
// Formatting

std::string fmtNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string dumpJson(const Json& j) {
  // Override strings come from the command line and may not be UTF-8.
  return j.dump(-1, ' ', false, Json::error_handler_t::replace);
}

// Strings from the input are quoted shortened, so a message stays a line.
std::string jsonQuote(const std::string& s) { return quoteKey(s); }

// At most 12 items, then how many more: a message stays a few lines.
std::string quotedList(const std::vector<std::string>& items) {
  constexpr size_t kShown = 12;
  std::string out;
  for (size_t i = 0; i < items.size() && i < kShown; ++i) out += (out.empty() ? "" : ", ") + jsonQuote(items[i]);
  if (items.size() > kShown) out += ", ... (" + std::to_string(items.size() - kShown) + " more)";
  return out;
}

// Compact JSON of j, stopping once out holds more than budget characters and
// below a fixed depth (a value may be nested 100,000 deep: no deep recursion).
void dumpBounded(const Json& j, std::string& out, size_t budget, int depth) {
  if (out.size() > budget) return;
  if (j.is_structured()) {
    const bool array = j.is_array();
    if (depth >= 16) {
      out += array ? "[...]" : "{...}";
      return;
    }
    out += array ? '[' : '{';
    bool first = true;
    for (auto it = j.begin(); it != j.end() && out.size() <= budget; ++it) {
      if (!first) out += ',';
      first = false;
      if (!array) out += jsonQuote(it.key()) + ":";
      dumpBounded(*it, out, budget, depth + 1);
    }
    out += array ? ']' : '}';
  } else if (j.is_string()) {
    out += jsonQuote(j.get<std::string>());
  } else {
    out += dumpJson(j);
  }
}

// The "got ..." part of a message: the offending JSON, cut short if long.
std::string describe(const Json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) return fmtNumber(j.get<double>());
  std::string s;
  dumpBounded(j, s, 60, 0);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

bool isPlainKey(const std::string& key) {
  return !key.empty() &&
         std::all_of(key.begin(), key.end(), [](unsigned char c) { return std::isalnum(c) || c == '_' || c == '-'; });
}

// JSON paths: "media[0].phase.k"; keys that would be ambiguous are quoted.
std::string keyPath(const std::string& parent, const std::string& key) {
  if (!isPlainKey(key)) return parent + "[" + jsonQuote(key) + "]";
  return parent.empty() ? key : parent + "." + key;
}

std::string indexPath(const std::string& parent, size_t i) { return parent + "[" + std::to_string(i) + "]"; }

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// ---------------------------------------------------------------------------
// Reading JSON with paths

struct Context {
  std::string source;
  std::string baseDir;
  // JSON paths written by --set, so a validation error can say where its
  // value came from.
  std::vector<std::pair<std::string, std::string>> overridden;

  std::string origin(const std::string& path) const {
    for (auto it = overridden.rbegin(); it != overridden.rend(); ++it) {
      const std::string& p = it->first;
      const bool under = path.compare(0, p.size(), p) == 0 &&
                         (path.size() == p.size() || path[p.size()] == '.' || path[p.size()] == '[');
      if (under) return " (set by --set " + jsonQuote(it->second) + ")";
    }
    return {};
  }

  std::string resolve(const std::string& file) const {
    const fs::path p(file);
    if (p.is_absolute() || baseDir.empty()) return file;
    return (fs::path(baseDir) / p).string();
  }
};

[[noreturn]] void failAt(const Context& ctx, const std::string& path, const std::string& what,
                         const std::string& originPath) {
  fail(ctx.source, ": ", path.empty() ? "" : path + ": ", what, ctx.origin(originPath));
}

// A closed, open or half-open interval of finite numbers.
struct Range {
  double lo = -kInfinity, hi = kInfinity;
  bool loOpen = false, hiOpen = false;

  static Range any() { return {}; }
  static Range atLeast(double a) { return {a, kInfinity, false, false}; }
  static Range above(double a) { return {a, kInfinity, true, false}; }
  static Range open(double a, double b) { return {a, b, true, true}; }
  static Range closed(double a, double b) { return {a, b, false, false}; }

  bool contains(double v) const {
    return std::isfinite(v) && (loOpen ? v > lo : v >= lo) && (hiOpen ? v < hi : v <= hi);
  }
  std::string text() const {
    const bool hasLo = lo > -kInfinity, hasHi = hi < kInfinity;
    if (hasLo && hasHi)
      return std::string("in ") + (loOpen ? "(" : "[") + fmtNumber(lo) + ", " + fmtNumber(hi) + (hiOpen ? ")" : "]");
    if (hasLo) return (loOpen ? "> " : ">= ") + fmtNumber(lo);
    if (hasHi) return (hiOpen ? "< " : "<= ") + fmtNumber(hi);
    return {};
  }
};

class Object;

// A cursor on one JSON value: knows its path and turns the value into typed
// data or a precise error.
class Value {
 public:
  Value(const Json& j, std::string path, const Context& ctx) : j_(&j), path_(std::move(path)), ctx_(&ctx) {}

  const Json& json() const { return *j_; }
  const std::string& path() const { return path_; }
  const Context& ctx() const { return *ctx_; }

  [[noreturn]] void fail(const std::string& what) const { failAt(*ctx_, path_, what, path_); }
  [[noreturn]] void expected(const std::string& what) const { fail("expected " + what + ", got " + describe(*j_)); }

  double number(const Range& r = Range::any(), const std::string& noun = "a number") const {
    if (!j_->is_number() || !r.contains(j_->get<double>())) {
      const std::string range = r.text();
      expected(range.empty() ? noun : noun + " " + range);
    }
    return j_->get<double>();
  }

  // Integral JSON numbers only; 4.0 passes, 4.5 does not.
  int64_t integer(int64_t lo, int64_t hi) const {
    bool integral = false, tooLarge = false, tooSmall = false;  // beyond int64
    int64_t v = 0;
    if (j_->is_number_unsigned()) {
      const uint64_t u = j_->get<uint64_t>();
      integral = true;
      tooLarge = u > static_cast<uint64_t>(INT64_MAX);
      v = tooLarge ? 0 : static_cast<int64_t>(u);
    } else if (j_->is_number_integer()) {
      integral = true;
      v = j_->get<int64_t>();
    } else if (j_->is_number_float()) {
      const double d = j_->get<double>();
      integral = std::isfinite(d) && d == std::floor(d);
      tooLarge = integral && d >= 9.2e18;
      tooSmall = integral && d <= -9.2e18;
      v = integral && !tooLarge && !tooSmall ? static_cast<int64_t>(d) : 0;
    }
    tooLarge = tooLarge || (integral && v > hi);
    tooSmall = tooSmall || (integral && v < lo);
    if (integral && !tooLarge && !tooSmall) return v;
    // Name the bound that was broken; the upper one is rarely relevant.
    if (tooLarge) expected("an integer <= " + std::to_string(hi));
    expected(lo == INT64_MIN ? "an integer" : "an integer >= " + std::to_string(lo));
  }

  int intIn(int lo, int hi = INT_MAX) const { return static_cast<int>(integer(lo, hi)); }

  uint64_t unsignedInteger() const {
    if (j_->is_number_unsigned()) return j_->get<uint64_t>();
    if (j_->is_number_float()) {
      const double d = j_->get<double>();
      if (d >= 0 && d < 18446744073709551616.0 && d == std::floor(d)) return static_cast<uint64_t>(d);
    }
    expected("an integer >= 0");
  }

  bool boolean() const {
    if (!j_->is_boolean()) expected("true or false");
    return j_->get<bool>();
  }

  std::string string() const {
    if (!j_->is_string()) expected("a string");
    return j_->get<std::string>();
  }

  std::string oneOf(const std::vector<std::string>& choices) const {
    if (j_->is_string()) {
      const std::string s = j_->get<std::string>();
      if (std::find(choices.begin(), choices.end(), s) != choices.end()) return s;
    }
    expected("one of " + quotedList(choices));
  }

  size_t arraySize(const std::string& what = "an array") const {
    if (!j_->is_array()) expected(what);
    return j_->size();
  }

  Value operator[](size_t i) const { return Value((*j_)[i], indexPath(path_, i), *ctx_); }

  Vec3 vec3() const {
    if (!j_->is_array() || j_->size() != 3) expected("an array of 3 numbers");
    const Value& self = *this;
    return {self[0].number(), self[1].number(), self[2].number()};
  }

  Vec3 nonZeroVec3() const {
    const Vec3 v = vec3();
    if (length2(v) == 0) expected("a non-zero vector");
    return v;
  }

  // A grey number or [r, g, b], each channel within r.
  RGB colour(const Range& r) const {
    if (j_->is_number()) {
      const double v = number(r, "a colour (a number or [r, g, b]) with components");
      return RGB(v);
    }
    if (!j_->is_array() || j_->size() != 3) expected("a colour: a number or an array of 3 numbers");
    const Value& self = *this;
    const std::string noun = "a colour component";
    return {self[0].number(r, noun), self[1].number(r, noun), self[2].number(r, noun)};
  }

  Object object() const;

 private:
  const Json* j_;
  std::string path_;
  const Context* ctx_;
};

// A cursor on a JSON object that records every key asked for; finish()
// rejects the keys nobody asked for (pbrt-v4's ReportUnused, Mitsuba's
// unqueried()), so the set of allowed keys is simply what the code reads.
class Object {
 public:
  explicit Object(const Value& v) : self_(v) {}

  const Value& value() const { return self_; }
  const std::string& path() const { return self_.path(); }

  std::optional<Value> optional(const std::string& key) {
    note(key);
    const auto it = self_.json().find(key);
    if (it == self_.json().end()) return std::nullopt;
    return Value(*it, keyPath(path(), key), self_.ctx());
  }

  // hint, when given, says what the key should hold ("one of ...").
  Value required(const std::string& key, const std::string& hint = {}) {
    if (auto v = optional(key)) return *v;
    std::string what =
        path().empty() ? "missing required top-level key " + jsonQuote(key) : "missing required key " + jsonQuote(key);
    if (!hint.empty()) {
      what += " (expected " + hint + ")";
    } else {
      // The keys that are there often show the typo at once.
      std::vector<std::string> present;
      for (auto it = self_.json().begin(); it != self_.json().end(); ++it) present.push_back(it.key());
      what += present.empty() ? " (the object is empty)" : " (present: " + quotedList(present) + ")";
    }
    self_.fail(what);
  }

  void finish() const {
    for (auto it = self_.json().begin(); it != self_.json().end(); ++it) {
      const std::string& key = it.key();
      if (std::find(queried_.begin(), queried_.end(), key) != queried_.end()) continue;
      std::string what = path().empty() ? "unknown top-level key " + jsonQuote(key) : "unknown key " + jsonQuote(key);
      std::string best;  // suggest only near misses
      size_t bestDistance = SIZE_MAX;
      for (const std::string& q : queried_) {
        const size_t d = editDistance(key, q);
        if (d <= std::max<size_t>(2, q.size() / 3) && d < q.size() && d < bestDistance) bestDistance = d, best = q;
      }
      what += " (";
      if (!best.empty()) what += "did you mean " + jsonQuote(best) + "? ";
      what += queried_.empty() ? "no keys are allowed here)" : "allowed: " + quotedList(queried_) + ")";
      failAt(self_.ctx(), path(), what, keyPath(path(), key));
    }
  }

 private:
  void note(const std::string& key) {
    if (std::find(queried_.begin(), queried_.end(), key) == queried_.end()) queried_.push_back(key);
  }

  Value self_;
  std::vector<std::string> queried_;  // in the order asked, for the message
};

Object Value::object() const {
  if (!j_->is_object()) expected("an object");
  return Object(*this);
}

// ---------------------------------------------------------------------------
// Strict JSON text: duplicate keys, NUL bytes and deep nesting refused,
// linear time (scene/json_reader.cpp).

Json parseJsonText(const std::string& text, const std::string& source) { return readStrictJson(text, source); }

// ---------------------------------------------------------------------------
// --set overrides

bool parseIndex(const std::string& s, size_t& index) {
  const auto digit = [](unsigned char c) { return std::isdigit(c) != 0; };
  if (s.empty() || !std::all_of(s.begin(), s.end(), digit)) return false;
  index = s.size() > 18 ? SIZE_MAX : static_cast<size_t>(std::stoull(s));  // huge = past any end
  return true;
}

[[noreturn]] void badOverride(const std::string& text, const std::string& what) {
  fail("--set: ", shortenForMessage(text, 80), ": ", what);
}

// "dotted.key=VALUE": walks (and where needed creates) the path, then sets
// the value, parsed as JSON or else taken as a string.
void applyOverride(Json& root, const std::string& text, Context& ctx) {
  const auto bad = [&text](const std::string& what) { badOverride(text, what); };
  const size_t eq = text.find('=');
  if (eq == std::string::npos) bad("expected \"dotted.key=VALUE\", got no \"=\"");
  const std::string key = text.substr(0, eq), valueText = text.substr(eq + 1);
  if (key.empty()) bad("expected \"dotted.key=VALUE\", got an empty key");

  std::vector<std::string> parts;
  for (size_t start = 0;;) {
    const size_t dot = key.find('.', start);
    parts.push_back(key.substr(start, dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  if (std::find(parts.begin(), parts.end(), std::string()) != parts.end())
    bad("expected a dotted key with non-empty parts, got " + jsonQuote(key));

  Json value = Json::parse(valueText, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = valueText;
  if (jsonDepth(value) > limits::kMaxJsonDepth)
    bad("expected a value nested at most " + std::to_string(limits::kMaxJsonDepth) + " levels deep");

  Json* node = &root;
  std::string path;
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string& part = parts[i];
    const bool last = i + 1 == parts.size();
    const std::string where = path.empty() ? "the top level" : path;
    if (node->is_array()) {
      size_t index = 0;
      if (!parseIndex(part, index)) bad("expected an array index into " + where + ", got " + jsonQuote(part));
      if (index >= node->size())
        bad("expected an index below " + std::to_string(node->size()) + " (the length of " + where + "), got " + part);
      node = &(*node)[index];
      path = indexPath(path, index);
    } else if (node->is_object()) {
      if (!node->contains(part)) (*node)[part] = last ? Json() : Json::object();
      node = &(*node)[part];
      path = keyPath(path, part);
    } else {
      bad("expected " + where + " to be an object or an array, got " + describe(*node));
    }
  }
  *node = std::move(value);
  ctx.overridden.emplace_back(path, text);
}

// ---------------------------------------------------------------------------
// Blocks

const std::vector<std::string> kLightTypes = {"point", "quad", "directional", "environment"};
const std::vector<std::string> kMaterialTypes = {"diffuse", "mirror", "glass"};
const std::vector<std::string> kShapeTypes = {"mesh", "sphere", "quad", "box"};
const std::vector<std::string> kMediumTypes = {"vdb", "homogeneous"};
const std::vector<std::string> kPhaseTypes = {"isotropic", "hg", "schlick"};

std::string readType(Object& o, const std::vector<std::string>& types) {
  return o.required("type", "one of " + quotedList(types)).oneOf(types);
}

std::string vecText(const Vec3& v) {
  return "[" + fmtNumber(v.x) + ", " + fmtNumber(v.y) + ", " + fmtNumber(v.z) + "]";
}

// Reads u and v of a parallelogram; they must span an area.
void readEdges(Object& o, Vec3& u, Vec3& v) {
  u = o.required("u").vec3();
  const Value vv = o.required("v");
  v = vv.vec3();
  if (length2(cross(u, v)) == 0) vv.expected("a vector not parallel to u (" + vecText(u) + ")");
}

// An axis-aligned box must have volume: min < max on each axis.
void checkBox(const Object& o, const Vec3& lo, const Vec3& hi) {
  for (int a = 0; a < 3; ++a)
    if (!(lo[a] < hi[a]))
      o.value().fail("expected min strictly less than max on every axis, got min " + vecText(lo) + " and max " +
                     vecText(hi) + " (axis " + "xyz"[a] + ")");
}

Affine rotation(const Vec3& axis, double degrees) {
  const Vec3 k = normalize(axis);
  // Quarter turns exactly, so that 90 degrees maps +x onto +y with no residue.
  const double d = std::fmod(degrees, 360.0);
  double c, s;
  if (std::fmod(d, 90.0) == 0) {
    const int q = (static_cast<int>(d / 90.0) + 4) % 4;
    const double cs[4] = {1, 0, -1, 0}, sn[4] = {0, 1, 0, -1};
    c = cs[q], s = sn[q];
  } else {
    const double rad = d * kPi / 180.0;
    c = std::cos(rad), s = std::sin(rad);
  }
  // Rodrigues: R = c I + s [k]x + (1 - c) k k^T.
  const double K[3][3] = {{0, -k.z, k.y}, {k.z, 0, -k.x}, {-k.y, k.x, 0}};
  Affine r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = (i == j ? c : 0) + s * K[i][j] + (1 - c) * k[i] * k[j];
  return r;
}

Affine parseTransform(const Value& v) {
  Object o = v.object();
  const auto matrix = o.optional("matrix");
  const auto translate = o.optional("translate");
  const auto scale = o.optional("scale");
  const auto rotate = o.optional("rotate");
  o.finish();

  if (matrix) {
    const std::pair<const char*, bool> others[] = {
        {"translate", translate.has_value()}, {"scale", scale.has_value()}, {"rotate", rotate.has_value()}};
    for (const auto& [key, present] : others)
      if (present) v.fail(std::string("expected \"matrix\" alone, got it together with \"") + key + "\"");
    if (!matrix->json().is_array() || matrix->json().size() != 16)
      matrix->expected("an array of 16 numbers (a 4x4 matrix, row-major)");
    double m[16];
    for (size_t i = 0; i < 16; ++i) m[i] = (*matrix)[i].number();
    if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1)
      matrix->fail("expected the last row [0, 0, 0, 1] (an affine map), got [" + fmtNumber(m[12]) + ", " +
                   fmtNumber(m[13]) + ", " + fmtNumber(m[14]) + ", " + fmtNumber(m[15]) + "]");
    Affine a;
    double largest = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) a.m[i][j] = m[4 * i + j];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) largest = std::max(largest, std::abs(a.m[i][j]));
    // Relative test: a determinant tiny against the entries is singular in doubles.
    const double det = a.determinant();
    if (!(std::abs(det) > 1e-12 * largest * largest * largest) || !std::isfinite(det))
      matrix->fail("expected an invertible 3x3 part, got determinant " + fmtNumber(det));
    return a;
  }

  Affine s, r, t;
  if (scale) {
    Vec3 f;
    if (scale->json().is_number()) {
      f = Vec3(scale->number());
      if (f.x == 0) scale->expected("a non-zero scale factor");
    } else if (scale->json().is_array() && scale->json().size() == 3) {
      for (size_t i = 0; i < 3; ++i) {
        const Value c = (*scale)[i];
        f[static_cast<int>(i)] = c.number();
        if (f[static_cast<int>(i)] == 0) c.expected("a non-zero scale factor");
      }
    } else {
      scale->expected("a non-zero number or an array of 3 non-zero numbers");
    }
    s.m[0][0] = f.x, s.m[1][1] = f.y, s.m[2][2] = f.z;
  }
  if (rotate) {
    if (!rotate->json().is_array() || rotate->json().size() != 4) rotate->expected("[axis x, axis y, axis z, degrees]");
    const Vec3 axis((*rotate)[0].number(), (*rotate)[1].number(), (*rotate)[2].number());
    const double degrees = (*rotate)[3].number();
    if (length2(axis) == 0) rotate->expected("a non-zero rotation axis");
    r = rotation(axis, degrees);
  }
  if (translate) {
    const Vec3 d = translate->vec3();
    t.m[0][3] = d.x, t.m[1][3] = d.y, t.m[2][3] = d.z;
  }
  return t * (r * s);  // scale first, then rotate, then translate
}

CameraDesc parseCamera(const Value& v) {
  Object o = v.object();
  CameraDesc c;
  c.position = o.required("position").vec3();
  const Value lookAt = o.required("look_at");
  c.lookAt = lookAt.vec3();
  const auto up = o.optional("up");
  if (up) c.up = up->vec3();
  if (auto fov = o.optional("fov")) c.fov = fov->number(Range::open(0, 180));
  if (auto res = o.optional("resolution")) {
    if (!res->json().is_array() || res->json().size() != 2) res->expected("[width, height], two integers >= 1");
    c.width = (*res)[0].intIn(1);
    c.height = (*res)[1].intIn(1);
  }
  if (auto sh = o.optional("shutter")) {
    if (!sh->json().is_array() || sh->json().size() != 2) sh->expected("[open, close], two numbers in seconds");
    c.shutterOpen = (*sh)[0].number();
    c.shutterClose = (*sh)[1].number();
    if (c.shutterOpen > c.shutterClose)
      sh->fail("expected open <= close, got open " + fmtNumber(c.shutterOpen) + " > close " +
               fmtNumber(c.shutterClose));
  }
  o.finish();

  const Vec3 forward = c.lookAt - c.position;
  if (length2(forward) == 0) lookAt.expected("a point different from camera.position");
  // Also catches up = [0,0,0]: normalize() gives NaN and the test fails.
  if (!(length(cross(normalize(forward), normalize(c.up))) > 1e-9))
    failAt(v.ctx(), keyPath(v.path(), "up"),
           "expected a vector not parallel to the view direction look_at - position = " + vecText(forward) + ", got " +
               (up ? describe(up->json()) : "[0,1,0] (the default)"),
           keyPath(v.path(), "up"));
  return c;
}

LightDesc parseLight(const Value& v) {
  Object o = v.object();
  LightDesc l;
  l.jsonPath = v.path();
  const std::string type = readType(o, kLightTypes);
  const Range radiometric = Range::atLeast(0);
  if (type == "point") {
    l.type = LightDesc::Type::Point;
    l.position = o.required("position").vec3();
    l.intensity = o.required("intensity").colour(radiometric);
  } else if (type == "quad") {
    l.type = LightDesc::Type::Quad;
    l.corner = o.required("corner").vec3();
    readEdges(o, l.u, l.v);
    l.radiance = o.required("radiance").colour(radiometric);
  } else if (type == "directional") {
    l.type = LightDesc::Type::Directional;
    l.direction = normalize(o.required("direction").nonZeroVec3());
    l.irradiance = o.required("irradiance").colour(radiometric);
  } else {
    l.type = LightDesc::Type::Environment;
    l.radiance = o.required("radiance").colour(radiometric);
  }
  o.finish();
  return l;
}

MaterialDesc parseMaterial(const Value& v, const std::string& name) {
  Object o = v.object();
  MaterialDesc m;
  m.name = name;
  const std::string type = readType(o, kMaterialTypes);
  if (type == "diffuse") {
    m.type = MaterialDesc::Type::Diffuse;
    if (auto a = o.optional("albedo")) m.albedo = a->colour(Range::closed(0, 1));
  } else if (type == "mirror") {
    m.type = MaterialDesc::Type::Mirror;
    if (auto r = o.optional("reflectance")) m.reflectance = r->colour(Range::closed(0, 1));
  } else {
    m.type = MaterialDesc::Type::Glass;
    if (auto ior = o.optional("ior")) m.ior = ior->number(Range::above(0));
  }
  o.finish();
  return m;
}

// Material names in SceneDesc::materials order, and a hash index of them
// (a shape's lookup must not scan 100,000 names).
struct MaterialIndex {
  std::vector<std::string> names;
  std::unordered_map<std::string, int> index;
  void add(const std::string& name) {
    index.emplace(name, int(names.size()));
    names.push_back(name);
  }
};

// A referenced file: a non-empty path, resolved against the scene's folder.
// Not opened here, and frame patterns such as "####" stay as written.
std::string readPath(const Value& f) {
  const std::string file = f.string();
  if (file.empty()) f.expected("a file path");
  return f.ctx().resolve(file);
}

std::string lowercase(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

ShapeDesc parseShape(const Value& v, const MaterialIndex& materials) {
  Object o = v.object();
  ShapeDesc s;
  s.jsonPath = v.path();
  const std::string type = readType(o, kShapeTypes);
  if (type == "mesh") {
    s.type = ShapeDesc::Type::Mesh;
    const Value file = o.required("file");
    const std::string ext = lowercase(fs::path(file.string()).extension().string());
    if (ext != ".obj" && ext != ".ply") file.expected("a path ending in .obj or .ply");
    s.file = readPath(file);
    // Required, as the spec's table lists it without a default.
    s.transform = parseTransform(o.required("transform"));
    if (auto smooth = o.optional("smooth")) s.smooth = smooth->boolean();
  } else if (type == "sphere") {
    s.type = ShapeDesc::Type::Sphere;
    s.center = o.required("center").vec3();
    s.radius = o.required("radius").number(Range::above(0));
  } else if (type == "quad") {
    s.type = ShapeDesc::Type::Quad;
    s.corner = o.required("corner").vec3();
    readEdges(o, s.u, s.v);
  } else {
    s.type = ShapeDesc::Type::Box;
    s.min = o.required("min").vec3();
    s.max = o.required("max").vec3();
    checkBox(o, s.min, s.max);
  }
  if (auto m = o.optional("material")) {
    const std::string name = m->string();
    const auto it = materials.index.find(name);
    if (it == materials.index.end())
      m->expected("the name of a material defined in \"materials\" (" +
                  (materials.names.empty() ? std::string("none are defined") : quotedList(materials.names)) + ")");
    s.material = it->second;
  }
  o.finish();
  return s;
}

PhaseDesc parsePhase(const Value& v) {
  Object o = v.object();
  PhaseDesc p;
  const std::string type = readType(o, kPhaseTypes);
  if (type == "hg") {
    p.type = PhaseDesc::Type::HenyeyGreenstein;
    p.param = o.required("g").number(Range::open(-1, 1));
  } else if (type == "schlick") {
    p.type = PhaseDesc::Type::Schlick;
    p.param = o.required("k").number(Range::open(-1, 1));
  }
  o.finish();
  return p;
}

// Format 1.1: media[i].emission and media[i].velocity.
EmissionDesc parseEmission(const Value& v) {
  Object o = v.object();
  EmissionDesc e;
  e.enabled = true;
  e.grid = o.required("grid", "the name of a scalar grid in the medium's file").string();
  if (auto s = o.optional("scale")) e.scale = s->number(Range::atLeast(0));
  const auto color = o.optional("color");
  const auto bb = o.optional("blackbody");
  if (color && bb) v.fail("\"color\" and \"blackbody\" are exclusive; give one of them");
  if (color) e.color = color->colour(Range::atLeast(0));
  if (bb) {
    Object b = bb->object();
    e.blackbody = true;
    e.temperatureGrid = b.required("grid", "the name of a scalar temperature grid in the medium's file").string();
    if (auto s = b.optional("scale")) e.temperatureScale = s->number();
    if (auto off = b.optional("offset")) e.temperatureOffset = off->number();
    if (auto ph = b.optional("physical")) e.physical = ph->boolean();
    b.finish();
  }
  o.finish();
  return e;
}

VelocityDesc parseVelocity(const Value& v) {
  Object o = v.object();
  VelocityDesc d;
  d.enabled = true;
  d.grid = o.required("grid", "the name of a vec3 grid in the medium's file").string();
  if (auto s = o.optional("scale")) d.scale = s->number();
  o.finish();
  return d;
}

MediumDesc parseMedium(const Value& v) {
  Object o = v.object();
  MediumDesc m;
  m.jsonPath = v.path();
  const std::string type = readType(o, kMediumTypes);
  if (type == "vdb") {
    m.type = MediumDesc::Type::Vdb;
    m.file = readPath(o.required("file"));
    if (auto grid = o.optional("grid")) m.grid = grid->string();
    if (auto scale = o.optional("density_scale")) m.densityScale = scale->number(Range::atLeast(0));
    if (auto t = o.optional("transform")) m.transform = parseTransform(*t);
    if (auto e = o.optional("emission")) m.emission = parseEmission(*e);
    if (auto vel = o.optional("velocity")) m.velocity = parseVelocity(*vel);
  } else {
    m.type = MediumDesc::Type::Homogeneous;
    const auto lo = o.optional("min"), hi = o.optional("max");
    if (lo.has_value() != hi.has_value())
      v.fail(std::string("expected both \"min\" and \"max\" or neither, got only ") + (lo ? "\"min\"" : "\"max\""));
    if (lo) {
      m.bounded = true;
      m.min = lo->vec3();
      m.max = hi->vec3();
      checkBox(o, m.min, m.max);
    }
  }
  if (auto a = o.optional("sigma_a")) m.sigmaA = a->colour(Range::atLeast(0));
  if (auto s = o.optional("sigma_s")) m.sigmaS = s->colour(Range::atLeast(0));
  if (auto p = o.optional("phase")) m.phase = parsePhase(*p);
  o.finish();
  return m;
}

RenderDesc parseRender(const Value& v) {
  Object o = v.object();
  RenderDesc r;
  if (auto x = o.optional("integrator")) r.integrator = x->oneOf({"photon", "path"});
  if (auto x = o.optional("spp")) r.spp = x->intIn(1);
  if (auto x = o.optional("max_depth")) r.maxDepth = x->intIn(0);
  if (auto x = o.optional("seed")) r.seed = x->unsignedInteger();
  if (auto x = o.optional("photons")) {
    Object p = x->object();
    const std::pair<const char*, std::optional<int64_t>*> maps[] = {{"direct", &r.photonsDirect},
                                                                    {"indirect", &r.photonsIndirect},
                                                                    {"caustic", &r.photonsCaustic},
                                                                    {"volume", &r.photonsVolume},
                                                                    {"volume_caustic", &r.photonsVolumeCaustic}};
    for (const auto& [key, field] : maps)
      if (auto n = p.optional(key)) *field = n->integer(0, INT64_MAX);
    p.finish();
  }
  if (auto x = o.optional("gather")) {
    Object g = x->object();
    if (auto k = g.optional("k")) r.gatherK = k->intIn(1);
    if (auto radius = g.optional("max_radius")) r.gatherMaxRadius = radius->number(Range::above(0));
    if (auto cache = g.optional("cache")) r.gatherCache = cache->boolean();
    g.finish();
  }
  if (auto x = o.optional("final_gather")) {
    Object fg = x->object();
    if (auto rays = fg.optional("rays")) r.finalGatherRays = rays->intIn(0);
    fg.finish();
  }
  if (auto x = o.optional("resample")) r.resample = x->boolean();
  if (auto x = o.optional("adaptive")) {
    Object a = x->object();
    r.adaptive = true;
    if (auto n = a.optional("max_spp")) r.adaptiveMaxSpp = n->intIn(1);
    if (auto t = a.optional("threshold")) r.adaptiveThreshold = t->number(Range::above(0));
    a.finish();
  }
  if (auto x = o.optional("march")) {
    Object m = x->object();
    if (auto mode = m.optional("mode")) r.marchMode = mode->oneOf({"adaptive", "fixed"});
    if (auto rule = m.optional("rule")) r.marchRule = rule->oneOf({"key", "radiance"});
    const Range positive = Range::above(0);
    if (auto h = m.optional("step")) r.marchStep = h->number(positive);
    if (auto h = m.optional("min_step")) r.marchMinStep = h->number(positive);
    if (auto h = m.optional("max_step")) r.marchMaxStep = h->number(positive);
    if (auto t = m.optional("tolerance")) r.marchTolerance = t->number(positive);
    if (auto n = m.optional("shadow_rays")) r.marchShadowRays = n->intIn(0);
    m.finish();
    if (r.marchMinStep && r.marchMaxStep && *r.marchMinStep > *r.marchMaxStep)
      x->fail("expected min_step <= max_step, got min_step " + fmtNumber(*r.marchMinStep) + " and max_step " +
              fmtNumber(*r.marchMaxStep));
  }
  if (auto x = o.optional("volume_direct")) r.volumeDirect = x->oneOf({"explicit", "photons"});
  if (auto x = o.optional("emission_distance")) r.emissionDistance = x->oneOf({"mis", "free_flight"});
  if (auto x = o.optional("emission_guiding")) r.emissionGuiding = x->number(Range{0, 1, false, true});
  if (auto x = o.optional("roulette_weight")) r.rouletteWeight = x->number(Range{0, 1, true, false});
  if (auto x = o.optional("emission_sampler")) r.emissionSampler = x->oneOf({"emission", "escape"});
  if (auto x = o.optional("progressive")) {
    Object pr = x->object();
    if (auto n = pr.optional("passes")) r.progressivePasses = n->intIn(1);
    if (auto a = pr.optional("alpha")) r.progressiveAlpha = a->number(Range::open(0, 1));
    pr.finish();
  }
  if (auto x = o.optional("time_limit")) r.timeLimit = x->number(Range::above(0));
  if (r.adaptive && (r.timeLimit || r.progressivePasses > 1))
    o.value().fail(std::string("render.adaptive cannot be combined with ") +
                   (r.timeLimit ? "render.time_limit" : "render.progressive.passes > 1") +
                   " (progressive passes average whole passes; drop one of them)");
  if (auto x = o.optional("memory_limit")) {
    double bytes = 0;
    if (x->json().is_number())
      bytes = x->number(Range::above(0), "a size in bytes");
    else if (!x->json().is_string() || !parseByteSize(x->json().get<std::string>(), &bytes))
      x->expected("a size: bytes, or a string such as \"8G\" or \"512MiB\"");
    r.memoryLimit = bytes;
  }
  o.finish();
  return r;
}

SceneDesc parseScene(const Json& root, const Context& ctx) {
  Object o = Value(root, "", ctx).object();
  SceneDesc s;
  s.camera = parseCamera(o.required("camera"));
  if (auto lights = o.optional("lights"))
    for (size_t i = 0, n = lights->arraySize(); i < n; ++i) s.lights.push_back(parseLight((*lights)[i]));

  // Materials first: shapes refer to them by name, wherever they appear in the file.
  MaterialIndex names;
  if (auto materials = o.optional("materials")) {
    materials->object();  // type check; every key is a name, so nothing is unknown
    for (auto it = materials->json().begin(); it != materials->json().end(); ++it) {
      const Value m(it.value(), keyPath(materials->path(), it.key()), ctx);
      s.materials.push_back(parseMaterial(m, it.key()));
      names.add(it.key());
    }
  }
  if (auto shapes = o.optional("shapes"))
    for (size_t i = 0, n = shapes->arraySize(); i < n; ++i) s.shapes.push_back(parseShape((*shapes)[i], names));
  if (auto media = o.optional("media"))
    for (size_t i = 0, n = media->arraySize(); i < n; ++i) s.media.push_back(parseMedium((*media)[i]));
  if (auto render = o.optional("render")) s.render = parseRender(*render);
  o.finish();
  return s;
}

}  // namespace

SceneDesc parseSceneText(const std::string& jsonText, const std::string& sourceName, const std::string& baseDir,
                         const std::vector<std::string>& overrides) {
  Context ctx{sourceName, baseDir, {}};
  Json root = parseJsonText(jsonText, sourceName);
  if (!root.is_object()) Value(root, "", ctx).expected("a JSON object at the top level");
  for (const std::string& o : overrides) applyOverride(root, o, ctx);

  SceneDesc scene = parseScene(root, ctx);
  scene.sourceName = sourceName;
  scene.baseDir = baseDir;
  validateSceneLimits(scene);
  scene.effectiveJson = dumpJson(root);
  return scene;
}

SceneDesc loadSceneFile(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, ": cannot open scene file: it is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, ": cannot open scene file: ", std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, ": cannot read scene file: ", std::strerror(errno));

  fs::path absolute = fs::absolute(path, ec);
  if (ec) fail(path, ": cannot open scene file: ", ec.message());
  return parseSceneText(text.str(), path, absolute.parent_path().string(), overrides);
}

}  // namespace murk
