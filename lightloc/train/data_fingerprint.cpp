// Data fingerprints: FNV-1a hashes of the poses and of the scan files' metadata.
#include "lightloc/train/data_fingerprint.h"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace lightloc::train {

namespace {

// FNV-1a, 64 bit: stable across runs and machines (std::hash is neither).
struct Fnv {
  uint64_t h = 1469598103934665603ull;
  void add(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  }
  void add(double v) { add(&v, sizeof v); }
  void add(uint64_t v) { add(&v, sizeof v); }
  void add(const std::string& s) {
    add(static_cast<uint64_t>(s.size()));
    add(s.data(), s.size());
  }
  std::string hex() const {
    char text[20];
    std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
    return text;
  }
};

// Size and mtime of a scan file; a missing file hashes as size 0 (its read fails later anyway).
void addFileStat(Fnv& hash, const std::filesystem::path& file) {
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(file, ec);
  hash.add(ec ? uint64_t{0} : size);
  const auto time = std::filesystem::last_write_time(file, ec);
  hash.add(ec ? uint64_t{0} : static_cast<uint64_t>(time.time_since_epoch().count()));
}

std::string sequenceLabel(const nlohmann::json& s) { return "sequence '" + s.value("name", std::string("?")) + "'"; }

}  // namespace

nlohmann::json dataFingerprint(const std::vector<data::Sequence>& sequences) {
  nlohmann::json out = nlohmann::json::array();
  for (const data::Sequence& seq : sequences) {
    Fnv poses, scans;
    for (const data::FrameInfo& f : seq.frames()) {
      poses.add(f.timestamp);
      const Eigen::Matrix4d m = f.sensor_to_world.matrix();
      poses.add(m.data(), sizeof(double) * 16);
      scans.add(f.file.string());
      addFileStat(scans, f.file);
    }
    out.push_back({{"name", seq.name()},
                   {"frames", seq.size()},
                   {"first_scan", seq.frames().front().file.string()},
                   {"last_scan", seq.frames().back().file.string()},
                   {"poses", poses.hex()},
                   {"scans", scans.hex()}});
  }
  return out;
}

std::string describeDataChange(const nlohmann::json& stored, const nlohmann::json& current) {
  if (stored == current) return "";
  if (!stored.is_array() || !current.is_array()) return "the training data fingerprint is unreadable";
  const size_t common = std::min(stored.size(), current.size());
  for (size_t i = 0; i < common; ++i) {
    const nlohmann::json& a = stored[i];
    const nlohmann::json& b = current[i];
    if (a == b) continue;
    if (a.value("name", "") != b.value("name", "")) {
      return "training sequence " + std::to_string(i) + " was '" + a.value("name", "") + "', now '" +
             b.value("name", "") + "'";
    }
    const std::string label = sequenceLabel(b);
    if (a.value("frames", uint64_t{0}) != b.value("frames", uint64_t{0})) {
      return label + " had " + std::to_string(a.value("frames", uint64_t{0})) + " frames, now " +
             std::to_string(b.value("frames", uint64_t{0}));
    }
    for (const char* key : {"first_scan", "last_scan"}) {
      if (a.value(key, "") != b.value(key, "")) {
        return label + ": its " + std::string(key == std::string("first_scan") ? "first" : "last") + " scan was " +
               a.value(key, "") + ", now " + b.value(key, "") + " (another frame range or folder)";
      }
    }
    if (a.value("poses", "") != b.value("poses", "")) return label + ": the poses or timestamps changed";
    if (a.value("scans", "") != b.value("scans", "")) {
      return label + ": the scan files changed (path, size or modification time)";
    }
    return label + ": its fingerprint changed";
  }
  if (stored.size() != current.size()) {
    return "the checkpoint has " + std::to_string(stored.size()) + " training sequences, the manifest " +
           std::to_string(current.size());
  }
  return "the training data changed";
}

}  // namespace lightloc::train
