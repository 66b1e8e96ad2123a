// Strict JSON for scene files, linear in the input's size (see json_reader.h).
#include "scene/json_reader.h"

#include <algorithm>
#include <cctype>
#include <unordered_set>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/limits.h"

namespace murk {
namespace {

using Json = nlohmann::ordered_json;

// Builds the document from nlohmann's SAX events. ordered_json's own DOM
// builder inserts keys with a linear search (ordered_map::emplace), which
// made 100,000 materials take 25 s; here each object keeps a hash set of
// its keys (also the duplicate check) and appends, so parsing is linear.
class Builder {
 public:
  explicit Builder(const std::string& source) : source_(source) {}

  bool null() { return put(Json(nullptr)); }
  bool boolean(bool v) { return put(Json(v)); }
  bool number_integer(Json::number_integer_t v) { return put(Json(v)); }
  bool number_unsigned(Json::number_unsigned_t v) { return put(Json(v)); }
  bool number_float(Json::number_float_t v, const Json::string_t&) { return put(Json(v)); }
  bool string(Json::string_t& v) { return put(Json(std::move(v))); }
  bool binary(Json::binary_t&) { return put(Json()); }  // not produced by the JSON lexer

  bool start_object(std::size_t) { return open(Json::object()); }
  bool start_array(std::size_t) { return open(Json::array()); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }

  bool key(Json::string_t& k) {
    Frame& f = frames_.back();
    if (!f.keys.insert(k).second) {
      const std::string path = containerPath(frames_.size());
      fail(source_, ": ", path.empty() ? "duplicate top-level key " : path + ": duplicate key ", quoteKey(k));
    }
    f.key = k;
    return true;
  }

  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) {
    errorPosition_ = position;
    errorWhat_ = ex.what();
    return false;
  }

  Json& root() { return root_; }
  size_t errorPosition() const { return errorPosition_; }
  const std::string& errorWhat() const { return errorWhat_; }

 private:
  struct Frame {
    Json* node;
    size_t index = 0;  // arrays: elements so far
    std::string key;   // objects: the current key
    std::unordered_set<std::string> keys;
  };

  // Where the next value goes.
  Json* slot(Json&& v) {
    if (frames_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    Frame& f = frames_.back();
    if (f.node->is_array()) {
      ++f.index;
      f.node->get_ref<Json::array_t&>().push_back(std::move(v));
      return &f.node->get_ref<Json::array_t&>().back();
    }
    // ordered_map is a std::vector of pairs: append without its linear find.
    auto& obj = f.node->get_ref<Json::object_t&>();
    obj.emplace_back(f.key, std::move(v));
    return &obj.back().second;
  }

  bool put(Json&& v) {
    slot(std::move(v));
    return true;
  }

  bool open(Json&& v) {
    if (frames_.size() >= size_t(limits::kMaxJsonDepth)) {
      const std::string path = containerPath(frames_.size() + 1);
      fail(source_, ": ", path.empty() ? "" : path + ": ", "nesting deeper than ", limits::kMaxJsonDepth,
           " levels (arrays and objects inside one another)");
    }
    Json* node = slot(std::move(v));
    frames_.push_back(Frame{node, 0, {}, {}});
    return true;
  }

  bool close() {
    frames_.pop_back();
    return true;
  }

  // The JSON path of the container frames_[n - 1] (the first n frames).
  std::string containerPath(size_t n) const {
    std::string path;
    for (size_t i = 0; i + 1 < n && i < frames_.size(); ++i) {
      const Frame& f = frames_[i];
      if (f.node->is_array()) {
        path += "[" + std::to_string(f.index == 0 ? 0 : f.index - 1) + "]";
      } else {
        const bool plain = !f.key.empty() && std::all_of(f.key.begin(), f.key.end(), [](unsigned char c) {
          return std::isalnum(c) || c == '_' || c == '-';
        });
        path += plain ? (path.empty() ? f.key : "." + f.key) : "[" + quoteKey(f.key) + "]";
      }
    }
    // A message stays a few lines however deep or long the keys are: the
    // start and the end of the path (found by fuzzing: 4 KB of nested keys).
    constexpr size_t kHead = 120, kTail = 200;
    if (path.size() > kHead + kTail + 40)
      path = path.substr(0, kHead) + " ... (" + std::to_string(path.size() - kHead - kTail) + " characters) ... " +
             path.substr(path.size() - kTail);
    return path;
  }

  const std::string& source_;
  Json root_;
  std::vector<Frame> frames_;
  size_t errorPosition_ = 0;
  std::string errorWhat_;
};

// nlohmann's messages start "[json.exception.parse_error.101] parse error at
// line 1, column 2: "; keep only the explanation.
std::string explanation(const std::string& what) {
  size_t start = what.find("] ");
  start = start == std::string::npos ? 0 : start + 2;
  const size_t colon = what.find(": ", start);
  return shortenForMessage(colon == std::string::npos ? what.substr(start) : what.substr(colon + 2), 200);
}

[[noreturn]] void failAtOffset(const std::string& text, const std::string& source, size_t offset,
                               const std::string& what) {
  offset = std::min(offset, text.size());
  const size_t line = 1 + size_t(std::count(text.begin(), text.begin() + long(offset), '\n'));
  const size_t lineStart = offset == 0 ? std::string::npos : text.rfind('\n', offset - 1);
  const size_t column = offset - (lineStart == std::string::npos ? 0 : lineStart + 1) + 1;
  fail(source, ": invalid JSON at line ", line, ", column ", column, " (byte offset ", offset, "): ", what);
}

}  // namespace

std::string shortenForMessage(const std::string& s, size_t maxChars) {
  std::string out;
  out.reserve(std::min(s.size(), maxChars + 3));
  for (size_t i = 0; i < s.size() && out.size() < maxChars; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c < 0x20 && c != '\n') || c == 0x7f ? '?' : char(c);
  }
  if (out.size() < s.size()) {
    // Do not leave half a UTF-8 sequence before the ellipsis.
    while (!out.empty() && (static_cast<unsigned char>(out.back()) & 0xC0) == 0x80) out.pop_back();
    if (!out.empty() && (static_cast<unsigned char>(out.back()) & 0xC0) == 0xC0) out.pop_back();
    out += "...";
  }
  return out;
}

std::string quoteKey(const std::string& key) {
  const std::string shown = key.size() > 60 ? shortenForMessage(key, 57) : key;
  return nlohmann::ordered_json(shown).dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

nlohmann::ordered_json readStrictJson(const std::string& text, const std::string& source) {
  // nlohmann's lexer takes a NUL byte for the end of input and ignores what
  // follows; a scene file has no business containing one.
  const size_t nul = text.find('\0');
  if (nul != std::string::npos) failAtOffset(text, source, nul, "unexpected NUL byte (is this a binary file?)");
  Builder b(source);
  if (!Json::sax_parse(text, &b, Json::input_format_t::json, /*strict=*/true, /*ignore_comments=*/false)) {
    // position counts characters read, the offending one included.
    const size_t pos = b.errorPosition();
    failAtOffset(text, source, pos > 0 ? pos - 1 : 0, explanation(b.errorWhat()));
  }
  return std::move(b.root());
}

int jsonDepth(const nlohmann::ordered_json& j) {
  // Iterative: a value from --set may be nested 100,000 deep.
  int deepest = 0;
  std::vector<std::pair<const nlohmann::ordered_json*, int>> todo{{&j, 1}};
  while (!todo.empty()) {
    const auto [node, depth] = todo.back();
    todo.pop_back();
    if (!node->is_structured()) continue;
    deepest = std::max(deepest, depth);
    if (deepest > limits::kMaxJsonDepth) return deepest;
    for (const auto& child : *node) todo.push_back({&child, depth + 1});
  }
  return deepest;
}

}  // namespace murk
