// The benchmarks' scans: a synthetic LiDAR frame (a ray caster over boxes, poles and the ground)
// and the reader of a KITTI .bin scan.
#include "tools/bench/synthetic_scan.h"

#include "base/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <random>
#include <string>

namespace lightloc::bench {

namespace {

// A ray from the sensor hits the nearest of: ground, building blocks and cars (boxes), poles.
struct Box {
  std::array<float, 3> lo, hi;
};

float hitBox(const std::array<float, 3>& o, const std::array<float, 3>& d, const Box& b) {
  float t0 = 0.0f, t1 = 1e30f;
  for (int a = 0; a < 3; ++a) {
    const float inv = 1.0f / d[a];
    float ta = (b.lo[a] - o[a]) * inv, tb = (b.hi[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1 && t0 > 0.0f ? t0 : 1e30f;
}

float hitPole(const std::array<float, 3>& o, const std::array<float, 3>& d, float px, float py, float height) {
  const float r = 0.15f, ox = o[0] - px, oy = o[1] - py;
  const float a = d[0] * d[0] + d[1] * d[1], b = 2 * (ox * d[0] + oy * d[1]), c = ox * ox + oy * oy - r * r;
  const float disc = b * b - 4 * a * c;
  if (disc < 0 || a < 1e-12f) return 1e30f;
  const float t = (-b - std::sqrt(disc)) / (2 * a);
  const float z = o[2] + t * d[2];
  return t > 0 && z >= 0 && z <= height ? t : 1e30f;
}

}  // namespace

std::vector<float> syntheticFrame() {
  std::vector<Box> boxes;
  for (int side : {-1, 1}) {
    for (float x0 = -110.0f; x0 < 110.0f; x0 += 26.0f) {
      const float depth = 12.0f + 6.0f * std::fabs(std::sin(x0)), h = 8.0f + 10.0f * std::fabs(std::cos(x0));
      const float y0 = side * 11.0f, y1 = side * (11.0f + depth);
      boxes.push_back({{x0, std::min(y0, y1), 0.0f}, {x0 + 21.0f, std::max(y0, y1), h}});
    }
    for (float x0 = -60.0f; x0 < 60.0f; x0 += 9.5f) {
      boxes.push_back({{x0, side * 5.2f - 0.9f, 0.0f}, {x0 + 4.5f, side * 5.2f + 0.9f, 1.5f}});
    }
  }
  std::vector<std::array<float, 2>> poles;
  for (float x = -100.0f; x < 100.0f; x += 15.0f) poles.push_back({x, -7.5f}), poles.push_back({x + 7.0f, 7.5f});
  const std::array<float, 3> origin{0.0f, 0.0f, 1.8f};
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.02f);
  std::vector<float> points;
  for (int beam = 0; beam < 64; ++beam) {
    const float elevation = (-22.5f + 45.0f * beam / 63.0f) * float(M_PI) / 180.0f;
    for (int az = 0; az < 2048; ++az) {
      const float azimuth = 2.0f * float(M_PI) * az / 2048.0f;
      const std::array<float, 3> d{std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                   std::sin(elevation)};
      float t = d[2] < 0 ? -origin[2] / d[2] : 1e30f;
      for (const Box& b : boxes) t = std::min(t, hitBox(origin, d, b));
      for (const auto& p : poles) t = std::min(t, hitPole(origin, d, p[0], p[1], 6.0f));
      if (t > 120.0f) continue;
      t += noise(rng);
      points.insert(points.end(), {origin[0] + t * d[0], origin[1] + t * d[1], origin[2] + t * d[2] - 1.8f});
    }
  }
  return points;
}

std::vector<float> readKittiXyz(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw InputError("bench: cannot open scan '" + path + "'");
  const auto bytes = static_cast<uint64_t>(in.tellg());
  if (bytes == 0 || bytes % 16 != 0) {
    throw InputError("bench: scan '" + path + "' has " + std::to_string(bytes) +
                     " bytes, not a whole number of (x, y, z, intensity) float32 records");
  }
  std::vector<float> raw(bytes / 4);
  in.seekg(0);
  in.read(reinterpret_cast<char*>(raw.data()), std::streamsize(bytes));
  std::vector<float> xyz;
  for (size_t i = 0; i < raw.size(); i += 4) xyz.insert(xyz.end(), {raw[i], raw[i + 1], raw[i + 2]});
  return xyz;
}

}  // namespace lightloc::bench
