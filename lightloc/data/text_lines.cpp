// Numeric text parsing with std::from_chars (locale-independent, exact round trip).
#include "lightloc/data/text_lines.h"

#include "base/error.h"

#include <charconv>
#include <cstdio>
#include <fstream>

namespace lightloc::data {

std::vector<TextLine> readTextLines(const std::filesystem::path& file, char comment) {
  if (std::filesystem::is_directory(file)) throw InputError(file.string() + ": is a folder, not a file");
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot open file");
  std::vector<TextLine> lines;
  std::string text;
  for (size_t number = 1; std::getline(in, text); ++number) {
    if (!text.empty() && text.back() == '\r') text.pop_back();  // files written on Windows
    const size_t first = text.find_first_not_of(" \t");
    if (first == std::string::npos) continue;
    if (comment != 0 && text[first] == comment) continue;
    lines.push_back({number, std::move(text)});
  }
  if (in.bad()) throw InputError(file.string() + ": read error");
  return lines;
}

size_t parseHeaderCount(std::string_view text, size_t limit, const std::string& where) {
  size_t value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || text.front() == '-' || text.front() == '+' || ec == std::errc::invalid_argument ||
      ptr != text.data() + text.size()) {
    throw InputError(where + ": " + quoteForMessage(text) + " is not a count (decimal digits)");
  }
  if (ec == std::errc::result_out_of_range || value > limit) {
    throw InputError(where + ": " + quoteForMessage(text) + " is more than the file's size allows (at most " +
                     std::to_string(limit) + ")");
  }
  return value;
}

std::vector<double> parseNumbers(std::string_view text, const std::string& where) {
  std::vector<double> numbers;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t begin = text.find_first_not_of(" \t,", pos);
    if (begin == std::string_view::npos) break;
    size_t end = text.find_first_of(" \t,", begin);
    if (end == std::string_view::npos) end = text.size();
    std::string_view token = text.substr(begin, end - begin);
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);  // from_chars rejects a leading '+'
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (ec != std::errc() || ptr != token.data() + token.size()) {
      throw InputError(where + ": field " + std::to_string(numbers.size() + 1) +
                       ": not a number: " + quoteForMessage(text.substr(begin, end - begin)));
    }
    numbers.push_back(value);
    pos = end;
  }
  return numbers;
}

std::vector<std::string> splitFields(std::string_view text, char separator) {
  std::vector<std::string> fields;
  size_t begin = 0;
  while (true) {
    const size_t end = text.find(separator, begin);
    std::string_view field = text.substr(begin, end == std::string_view::npos ? std::string_view::npos : end - begin);
    const size_t first = field.find_first_not_of(" \t");
    const size_t last = field.find_last_not_of(" \t");
    fields.emplace_back(first == std::string_view::npos ? std::string_view() : field.substr(first, last - first + 1));
    if (end == std::string_view::npos) break;
    begin = end + 1;
  }
  return fields;
}

std::string formatDouble(double value) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, ec == std::errc() ? ptr : buffer);
}

std::string lineLocation(const std::filesystem::path& file, size_t line) {
  return file.string() + ":" + std::to_string(line);
}

}  // namespace lightloc::data
