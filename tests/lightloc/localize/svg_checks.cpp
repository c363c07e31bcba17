// A minimal tag-balance checker: enough to catch unclosed or misnested elements and unescaped
// text without pulling an XML library into the tests.
#include "tests/lightloc/localize/svg_checks.h"

#include <fstream>
#include <sstream>

namespace lightloc::localize::test {
namespace {

std::string tagName(const std::string& tag) {
  std::size_t begin = tag[0] == '/' ? 1 : 0;
  std::size_t end = tag.find_first_of(" \t\n/>", begin);
  return tag.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
}

bool entityAt(const std::string& text, std::size_t position) {
  for (const char* entity : {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"}) {
    if (text.compare(position, std::char_traits<char>::length(entity), entity) == 0) return true;
  }
  return false;
}

}  // namespace

std::string xmlStructureProblem(const std::string& document) {
  std::vector<std::string> open;
  std::string root;
  std::size_t position = 0;
  while (position < document.size()) {
    const std::size_t lt = document.find('<', position);
    const std::string text = document.substr(position, lt == std::string::npos ? std::string::npos : lt - position);
    for (std::size_t amp = text.find('&'); amp != std::string::npos; amp = text.find('&', amp + 1)) {
      if (!entityAt(text, amp)) return "raw '&' in text near offset " + std::to_string(position + amp);
    }
    if (text.find('>') != std::string::npos) return "raw '>' in text near offset " + std::to_string(position);
    if (lt == std::string::npos) break;
    const std::size_t gt = document.find('>', lt);
    if (gt == std::string::npos) return "unterminated tag at offset " + std::to_string(lt);
    const std::string tag = document.substr(lt + 1, gt - lt - 1);
    if (tag.find('<') != std::string::npos) return "'<' inside a tag at offset " + std::to_string(lt);
    position = gt + 1;
    if (tag.empty()) return "empty tag at offset " + std::to_string(lt);
    if (tag[0] == '?' || tag[0] == '!') continue;
    const std::string name = tagName(tag);
    if (tag[0] == '/') {
      if (open.empty() || open.back() != name) return "closing </" + name + "> does not match the open element";
      open.pop_back();
    } else if (tag.back() != '/') {
      if (open.empty() && root.empty())
        root = name;
      else if (open.empty())
        return "second root element <" + name + ">";
      open.push_back(name);
    } else if (open.empty()) {
      return "self-closing element <" + name + "> outside the root";
    }
  }
  if (!open.empty()) return "<" + open.back() + "> is never closed";
  if (root != "svg") return "root element is <" + root + ">, not <svg>";
  return "";
}

std::size_t countOccurrences(const std::string& text, const std::string& needle) {
  std::size_t count = 0;
  for (std::size_t at = text.find(needle); at != std::string::npos; at = text.find(needle, at + needle.size())) ++count;
  return count;
}

std::vector<std::size_t> polylinePointCounts(const std::string& document) {
  std::vector<std::size_t> counts;
  for (std::size_t at = document.find("<polyline"); at != std::string::npos; at = document.find("<polyline", at + 1)) {
    const std::size_t begin = document.find("points=\"", at) + 8;
    const std::size_t end = document.find('"', begin);
    std::istringstream pairs(document.substr(begin, end - begin));
    std::size_t count = 0;
    for (std::string pair; pairs >> pair;) count += pair.find(',') != std::string::npos ? 1 : 0;
    counts.push_back(count);
  }
  return counts;
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream content;
  content << in.rdbuf();
  return content.str();
}

}  // namespace lightloc::localize::test
