// PCD v0.7 point files (PCL's format): header, then ascii lines or packed binary records.
// binary_compressed needs LZF and is rejected with a clear message.
#include "base/error.h"
#include "lightloc/data/binary_file.h"
#include "lightloc/data/scan_files.h"
#include "lightloc/data/text_lines.h"
#include "lightloc/data/warnings.h"

#include <algorithm>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace lightloc::data {

namespace {

struct PcdField {
  std::string name;
  ScalarType type;
  size_t count = 1;
  size_t offset = 0;       // byte offset in a binary record
  size_t first_value = 0;  // index of the first value in an ascii line
};

struct PcdHeader {
  std::vector<PcdField> fields;
  size_t points = 0;
  std::string data;       // "ascii" or "binary"
  size_t data_start = 0;  // byte offset of the first data byte
  size_t record_bytes = 0;
  size_t record_values = 0;
};

std::vector<std::string> words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

PcdHeader parsePcdHeader(const std::string& bytes, const std::filesystem::path& file) {
  // No count can exceed the file's size (every point, value and byte of it is in the file).
  auto parseCount = [&bytes](const std::string& text, const std::string& where) {
    return parseHeaderCount(text, bytes.size(), where);
  };
  PcdHeader header;
  std::vector<std::string> sizes, types, counts;
  std::optional<size_t> width, height, points;
  size_t pos = 0;
  for (size_t line_no = 1; pos < bytes.size(); ++line_no) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto w = words(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string where = lineLocation(file, line_no);
    const std::vector<std::string> values(w.begin() + 1, w.end());
    if (w[0] == "FIELDS") {
      for (const auto& name : values) header.fields.push_back({name, {}, 1, 0, 0});
    } else if (w[0] == "SIZE") {
      sizes = values;
    } else if (w[0] == "TYPE") {
      types = values;
    } else if (w[0] == "COUNT") {
      counts = values;
    } else if (w[0] == "WIDTH" && values.size() == 1) {
      width = parseCount(values[0], where + ": WIDTH");
    } else if (w[0] == "HEIGHT" && values.size() == 1) {
      height = parseCount(values[0], where + ": HEIGHT");
    } else if (w[0] == "POINTS" && values.size() == 1) {
      points = parseCount(values[0], where + ": POINTS");
    } else if (w[0] == "DATA") {
      header.data = values.empty() ? "" : values[0];
      header.data_start = std::min(pos, bytes.size());  // a DATA line without a newline ends the file
      break;
    } else if (w[0] != "VERSION" && w[0] != "VIEWPOINT") {
      throw InputError(where + ": unknown PCD header line " + quoteForMessage(line));
    }
  }
  if (header.data.empty()) throw InputError(file.string() + ": PCD header has no DATA line");
  if (header.data != "ascii" && header.data != "binary") {
    throw InputError(file.string() + ": PCD DATA " + quoteForMessage(header.data) +
                     " is not supported (use ascii or binary)");
  }
  const size_t n = header.fields.size();
  if (n == 0 || sizes.size() != n || types.size() != n || (!counts.empty() && counts.size() != n)) {
    throw InputError(file.string() + ": PCD header: FIELDS, SIZE, TYPE and COUNT must list the same number of fields");
  }
  for (size_t i = 0; i < n; ++i) {
    auto& f = header.fields[i];
    f.type.kind = types[i].size() == 1 ? types[i][0] : '?';
    f.type.size = parseCount(sizes[i], file.string() + ": SIZE of " + f.name);
    f.count = counts.empty() ? 1 : parseCount(counts[i], file.string() + ": COUNT of " + quoteForMessage(f.name));
    if (f.count == 0) throw InputError(file.string() + ": COUNT of " + quoteForMessage(f.name) + " is 0");
    if (!isSupportedScalar(f.type)) {
      throw InputError(file.string() + ": field " + quoteForMessage(f.name) + ": unsupported TYPE " +
                       quoteForMessage(types[i]) + " SIZE " + quoteForMessage(sizes[i]));
    }
    f.offset = header.record_bytes;
    f.first_value = header.record_values;
    header.record_bytes += f.type.size * f.count;
    header.record_values += f.count;
  }
  if (points) {
    header.points = *points;
  } else if (width && height) {
    if (*height != 0 && *width > bytes.size() / *height) {
      throw InputError(file.string() + ": PCD WIDTH x HEIGHT is more points than the file's size allows");
    }
    header.points = *width * *height;
  } else {
    throw InputError(file.string() + ": PCD header has neither POINTS nor WIDTH and HEIGHT");
  }
  return header;
}

const PcdField* findField(const PcdHeader& header, const std::string& name) {
  for (const auto& f : header.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

}  // namespace

PointCloud readPcdScan(const std::filesystem::path& file) {
  const std::string bytes = readFileBytes(file);
  const PcdHeader header = parsePcdHeader(bytes, file);
  const PcdField* fx = findField(header, "x");
  const PcdField* fy = findField(header, "y");
  const PcdField* fz = findField(header, "z");
  const PcdField* fi = findField(header, "intensity");
  if (!fx || !fy || !fz) throw InputError(file.string() + ": PCD has no x, y and z fields");
  PointCloud cloud;
  const size_t available = bytes.size() - header.data_start;
  // Each ascii value takes a character and a separator: a bound on the points, checked before the
  // reservation (which is 16 bytes a point, more than the file may hold).
  if (header.data == "ascii" && header.points > (available + 1) / (2 * header.record_values)) {
    throw InputError(file.string() + ": header says " + std::to_string(header.points) + " points, but " +
                     std::to_string(available) + " bytes of ascii data hold at most " +
                     std::to_string((available + 1) / (2 * header.record_values)));
  }
  if (header.data == "binary") {
    // Overflow-safe: points * record_bytes may not fit in 64 bits for a hostile header.
    if (header.record_bytes != 0 && header.points > available / header.record_bytes) {
      throw InputError(file.string() + ": binary data holds " + std::to_string(available) + " bytes, but " +
                       std::to_string(header.points) + " points of " + std::to_string(header.record_bytes) +
                       " bytes need " + std::to_string(header.points * header.record_bytes));
    }
    cloud.points.reserve(header.points);  // bounded by the file's size just above
    if (available > header.points * header.record_bytes) {
      warn(file.string() + ": " + std::to_string(available - header.points * header.record_bytes) +
           " bytes of binary data after the " + std::to_string(header.points) + " points of POINTS ignored");
    }
    for (size_t i = 0; i < header.points; ++i) {
      const char* record = bytes.data() + header.data_start + i * header.record_bytes;
      auto value = [record](const PcdField* f) {
        return static_cast<float>(decodeScalar(record + f->offset, f->type));
      };
      addPoint(cloud, value(fx), value(fy), value(fz), fi ? value(fi) : 0.0f);
    }
  } else {
    cloud.points.reserve(header.points);  // bounded by the file's size above
    size_t line_no = 0;
    size_t pos = header.data_start;
    while (pos < bytes.size() && cloud.read() < header.points) {
      size_t end = bytes.find('\n', pos);
      if (end == std::string::npos) end = bytes.size();
      const std::string_view line(bytes.data() + pos, end - pos);
      pos = end + 1;
      ++line_no;
      const std::string where = file.string() + ": data line " + std::to_string(line_no);
      const auto values = parseNumbers(line, where);
      if (values.empty()) continue;
      if (values.size() != header.record_values) {
        throw InputError(where + ": expected " + std::to_string(header.record_values) + " values, got " +
                         std::to_string(values.size()));
      }
      addPoint(cloud, static_cast<float>(values[fx->first_value]), static_cast<float>(values[fy->first_value]),
               static_cast<float>(values[fz->first_value]), fi ? static_cast<float>(values[fi->first_value]) : 0.0f);
    }
    if (cloud.read() != header.points) {
      throw InputError(file.string() + ": header says " + std::to_string(header.points) + " points, data has " +
                       std::to_string(cloud.read()));
    }
  }
  return finishScan(std::move(cloud), file);
}

}  // namespace lightloc::data
