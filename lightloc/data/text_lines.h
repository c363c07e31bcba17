// Line-oriented numeric text files (pose files, times, CSV tables) with errors naming file:line.
#pragma once

#include "base/message_text.h"

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace lightloc::data {

// One non-blank line of a text file and its 1-based line number.
struct TextLine {
  size_t number;
  std::string text;
};

// All lines of `file` that are neither blank nor comments starting with `comment` (0 = no comments).
// Throws InputError naming the file when it cannot be opened.
std::vector<TextLine> readTextLines(const std::filesystem::path& file, char comment = '#');

// Splits `text` on whitespace and commas and parses every field as a double ("nan"/"inf" allowed);
// throws InputError "<where>: field k: not a number: 'abc'".
std::vector<double> parseNumbers(std::string_view text, const std::string& where);

// Splits `text` on `separator` without interpreting the fields (CSV headers, mixed rows).
std::vector<std::string> splitFields(std::string_view text, char separator);

// Formats a double as the shortest text that reads back to the same value.
std::string formatDouble(double value);

// The message quoting of base/error.h, where every layer finds it.
using lightloc::quoteForMessage;

// A count in a file header (PCD POINTS, PLY element): decimal digits only and at most `limit`
// (what the file's size allows); InputError "<where>: ..." naming the value (quoted) otherwise.
size_t parseHeaderCount(std::string_view text, size_t limit, const std::string& where);

// "file:line" for error messages.
std::string lineLocation(const std::filesystem::path& file, size_t line);

}  // namespace lightloc::data
