// Structural checks on generated SVG text for the plot tests.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace lightloc::localize::test {

// Empty when every tag is closed in order, no text contains a raw '<' or '&' that is not an
// entity, and the root element is <svg>; otherwise a description of the first problem.
std::string xmlStructureProblem(const std::string& document);

// Number of non-overlapping occurrences of `needle`.
std::size_t countOccurrences(const std::string& text, const std::string& needle);

// The number of "x,y" pairs in each <polyline points="..."> attribute, in document order.
std::vector<std::size_t> polylinePointCounts(const std::string& document);

// Whole contents of a text file.
std::string readText(const std::filesystem::path& path);

}  // namespace lightloc::localize::test
