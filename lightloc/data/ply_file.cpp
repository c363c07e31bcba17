// PLY point files: the vertex element's x, y, z (and intensity if present); other elements are skipped.
#include "base/error.h"
#include "lightloc/data/binary_file.h"
#include "lightloc/data/scan_files.h"
#include "lightloc/data/text_lines.h"

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

namespace lightloc::data {

namespace {

struct PlyProperty {
  std::string name;
  ScalarType type;
  bool is_list = false;
  ScalarType count_type;  // for lists: the type of the leading item count
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

ScalarType plyType(const std::string& name, bool big_endian, const std::string& where) {
  struct Entry {
    const char* name;
    char kind;
    size_t size;
  };
  static const Entry kTypes[] = {{"char", 'I', 1},  {"int8", 'I', 1},    {"uchar", 'U', 1},  {"uint8", 'U', 1},
                                 {"short", 'I', 2}, {"int16", 'I', 2},   {"ushort", 'U', 2}, {"uint16", 'U', 2},
                                 {"int", 'I', 4},   {"int32", 'I', 4},   {"uint", 'U', 4},   {"uint32", 'U', 4},
                                 {"float", 'F', 4}, {"float32", 'F', 4}, {"double", 'F', 8}, {"float64", 'F', 8}};
  for (const auto& t : kTypes) {
    if (name == t.name) return {t.kind, t.size, big_endian};
  }
  throw InputError(where + ": unknown PLY type " + quoteForMessage(name));
}

struct PlyHeader {
  std::string format;
  std::vector<PlyElement> elements;
  size_t data_start = 0;
};

PlyHeader parsePlyHeader(const std::string& bytes, const std::filesystem::path& file) {
  PlyHeader header;
  size_t pos = 0;
  bool ended = false;
  for (size_t line_no = 1; pos < bytes.size() && !ended; ++line_no) {
    size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string where = lineLocation(file, line_no);
    std::istringstream in(line);
    std::string keyword;
    in >> keyword;
    if (line_no == 1) {
      if (keyword != "ply") throw InputError(file.string() + ": not a PLY file (first line is not 'ply')");
    } else if (keyword == "format") {
      in >> header.format;
      if (header.format != "ascii" && header.format != "binary_little_endian" && header.format != "binary_big_endian") {
        throw InputError(where + ": unknown PLY format " + quoteForMessage(header.format));
      }
    } else if (keyword == "element") {
      PlyElement element;
      std::string count;
      in >> element.name >> count;
      if (!in) throw InputError(where + ": malformed element line " + quoteForMessage(line));
      // Every record takes at least a byte of the file: no count may exceed its size.
      element.count =
          parseHeaderCount(count, bytes.size(), where + ": element " + quoteForMessage(element.name) + " count");
      header.elements.push_back(element);
    } else if (keyword == "property") {
      if (header.elements.empty()) throw InputError(where + ": property before any element");
      if (header.format.empty()) throw InputError(where + ": property before the format line");
      const bool big = header.format == "binary_big_endian";
      PlyProperty property;
      std::string type;
      in >> type;
      if (type == "list") {
        std::string count_type;
        in >> count_type >> type;
        property.is_list = true;
        property.count_type = plyType(count_type, big, where);
        // A float count (1e30, NaN) has no item count to convert to: the format allows integers only.
        if (property.count_type.kind == 'F') {
          throw InputError(where + ": list count type " + quoteForMessage(count_type) + " is not an integer type");
        }
      }
      in >> property.name;
      if (!in) throw InputError(where + ": malformed property line " + quoteForMessage(line));
      property.type = plyType(type, big, where);
      header.elements.back().properties.push_back(property);
    } else if (keyword == "end_header") {
      ended = true;
    } else if (keyword != "comment" && keyword != "obj_info" && !keyword.empty()) {
      throw InputError(where + ": unknown PLY header line " + quoteForMessage(line));
    }
  }
  if (!ended) throw InputError(file.string() + ": PLY header has no end_header");
  if (header.format.empty()) throw InputError(file.string() + ": PLY header has no format line");
  header.data_start = std::min(pos, bytes.size());  // an end_header without a newline ends the file
  return header;
}

int propertyIndex(const PlyElement& element, const std::string& name) {
  for (size_t i = 0; i < element.properties.size(); ++i) {
    if (element.properties[i].name == name && !element.properties[i].is_list) return static_cast<int>(i);
  }
  return -1;
}

// Reads one element record's values (lists are consumed but yield no value) from binary data at `pos`.
void readBinaryRecord(const std::string& bytes, size_t& pos, const PlyElement& element, std::vector<double>& values,
                      const std::filesystem::path& file) {
  values.clear();
  auto need = [&](size_t n) {
    if (pos + n > bytes.size()) throw InputError(file.string() + ": PLY binary data is truncated in " + element.name);
  };
  for (const auto& p : element.properties) {
    if (p.is_list) {
      need(p.count_type.size);
      const double items = decodeScalar(bytes.data() + pos, p.count_type);
      pos += p.count_type.size;
      if (items < 0) throw InputError(file.string() + ": negative list length in " + element.name);
      need(static_cast<size_t>(items) * p.type.size);
      pos += static_cast<size_t>(items) * p.type.size;
      values.push_back(0.0);
    } else {
      need(p.type.size);
      values.push_back(decodeScalar(bytes.data() + pos, p.type));
      pos += p.type.size;
    }
  }
}

}  // namespace

PointCloud readPlyScan(const std::filesystem::path& file) {
  const std::string bytes = readFileBytes(file);
  const PlyHeader header = parsePlyHeader(bytes, file);
  size_t vertex_index = header.elements.size();
  for (size_t i = 0; i < header.elements.size(); ++i) {
    if (header.elements[i].name == "vertex") vertex_index = i;
  }
  if (vertex_index == header.elements.size()) throw InputError(file.string() + ": PLY has no vertex element");
  const PlyElement& vertex = header.elements[vertex_index];
  const int ix = propertyIndex(vertex, "x"), iy = propertyIndex(vertex, "y"), iz = propertyIndex(vertex, "z");
  const int ii = propertyIndex(vertex, "intensity");
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(file.string() + ": PLY vertex has no x, y and z properties");

  PointCloud cloud;
  // A vertex takes at least a byte per property: the count is bounded by the file's size, the
  // reservation (16 bytes a point) by a small multiple of it.
  cloud.points.reserve(std::min<size_t>(vertex.count, bytes.size() / std::max<size_t>(1, vertex.properties.size())));
  auto add = [&](const std::vector<double>& v) {
    addPoint(cloud, static_cast<float>(v[ix]), static_cast<float>(v[iy]), static_cast<float>(v[iz]),
             ii >= 0 ? static_cast<float>(v[ii]) : 0.0f);
  };
  std::vector<double> values;
  if (header.format == "ascii") {
    for (const auto& p : vertex.properties) {
      if (p.is_list)
        throw InputError(file.string() + ": ascii PLY vertex with list property " + p.name + " is not supported");
    }
    // Each record of each element is one line; records of elements before the vertices are skipped.
    std::istringstream in(bytes.substr(header.data_start));
    std::string line;
    size_t line_no = 0;
    for (size_t e = 0; e <= vertex_index; ++e) {
      for (size_t r = 0; r < header.elements[e].count; ++r) {
        if (!std::getline(in, line))
          throw InputError(file.string() + ": PLY data ends inside " + header.elements[e].name);
        ++line_no;
        if (e != vertex_index) continue;
        const std::string where = file.string() + ": data line " + std::to_string(line_no);
        values = parseNumbers(line, where);
        if (values.size() < vertex.properties.size()) {
          throw InputError(where + ": expected " + std::to_string(vertex.properties.size()) + " values, got " +
                           std::to_string(values.size()));
        }
        add(values);
      }
    }
  } else {
    size_t pos = header.data_start;
    for (size_t e = 0; e <= vertex_index; ++e) {
      for (size_t r = 0; r < header.elements[e].count; ++r) {
        readBinaryRecord(bytes, pos, header.elements[e], values, file);
        if (e == vertex_index) add(values);
      }
    }
  }
  return finishScan(std::move(cloud), file);
}

}  // namespace lightloc::data
