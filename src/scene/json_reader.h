// Strict JSON for scene files: duplicate keys, NUL bytes and nesting deeper
// than limits::kMaxJsonDepth are refused; parsing is linear in the input's
// size; messages are short whatever the input.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace murk {

// Parses text (keys kept in file order). Throws murk::Error
// "<source>: invalid JSON at line L, column C (byte offset B): ..." or
// "<source>: <path>: duplicate key ..." / "nesting deeper than ...".
nlohmann::ordered_json readStrictJson(const std::string& text, const std::string& source);

// Nesting depth of arrays and objects (a scalar is 0), computed without
// recursion; stops counting past limits::kMaxJsonDepth.
int jsonDepth(const nlohmann::ordered_json& j);

// s cut to at most maxChars characters (then "..."), control bytes shown
// as '?': for quoting user data in one-line messages.
std::string shortenForMessage(const std::string& s, size_t maxChars = 60);

// A key or string value as a JSON string literal, shortened past 60 chars.
std::string quoteKey(const std::string& key);

}  // namespace murk
