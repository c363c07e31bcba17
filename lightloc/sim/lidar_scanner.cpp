// The scanner's error model:
// - a return needs the closest hit within [range_min, range_max];
// - it is lost with probability dropout + (1 - dropout) * 0.5 * (r / range_max)^2 * (1 - rho cos):
//   dark, grazing and far targets fade first, as their echo nears the detection threshold;
// - range noise is Gaussian along the ray, so a point keeps its beam's elevation exactly;
// - intensity = rho * (0.2 + 0.8 cos(incidence)), with 5 % multiplicative noise, in [0, 1].
#include "lightloc/sim/lidar_scanner.h"

#include "lightloc/sim/counter_rng.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

namespace lightloc::data::sim {

namespace {

constexpr float kNoReturn = std::numeric_limits<float>::quiet_NaN();

}  // namespace

LidarScanner::LidarScanner(SensorModel model, uint64_t seed, int threads)
    : model_(std::move(model)), seed_(seed), threads_(std::max(1, threads)) {
  for (double e : model_.elevations_deg) {
    cos_elevation_.push_back(std::cos(e * M_PI / 180.0));
    sin_elevation_.push_back(std::sin(e * M_PI / 180.0));
  }
}

void LidarScanner::scanColumns(const EmbreeScene& scene, const EmbreeScene* dynamic, const Eigen::Isometry3d& pose,
                               uint64_t frame_key, double phase, int first, int last, std::vector<float>& out) const {
  const size_t beams = cos_elevation_.size();
  const Eigen::Matrix3d rotation = pose.linear();
  const Eigen::Vector3f origin = pose.translation().cast<float>();
  const CounterRng noise(seed_, RngStream::kRangeNoise, {frame_key});
  const CounterRng dropout(seed_, RngStream::kDropout, {frame_key});
  const CounterRng speckle(seed_, RngStream::kIntensity, {frame_key});
  std::vector<RTCRayHit> rays(beams);
  std::vector<Eigen::Vector3d> local(beams);
  std::vector<Surface> hit_surface(beams);
  std::vector<Eigen::Vector3f> normal(beams);
  for (int column = first; column < last; ++column) {
    const double azimuth = 2.0 * M_PI * (column + phase) / model_.azimuth_steps;
    const double ca = std::cos(azimuth), sa = std::sin(azimuth);
    for (size_t b = 0; b < beams; ++b) {
      local[b] = Eigen::Vector3d(cos_elevation_[b] * ca, cos_elevation_[b] * sa, sin_elevation_[b]);
      const Eigen::Vector3f dir = (rotation * local[b]).cast<float>();
      RTCRayHit& r = rays[b];
      r.ray.org_x = origin.x(), r.ray.org_y = origin.y(), r.ray.org_z = origin.z();
      r.ray.dir_x = dir.x(), r.ray.dir_y = dir.y(), r.ray.dir_z = dir.z();
      r.ray.tnear = 0.0f;
      r.ray.tfar = static_cast<float>(model_.range_max_m);
      r.ray.time = 0.0f;
      r.ray.mask = ~0u;
      r.ray.id = static_cast<unsigned>(b);
      r.ray.flags = 0;
      r.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      r.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    scene.intersect(rays);
    std::fill(hit_surface.begin(), hit_surface.end(), Surface{SurfaceKind::kRoad, -1.0f});  // -1: no hit
    for (size_t b = 0; b < beams; ++b) {
      if (rays[b].hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
      hit_surface[b] = scene.surface(rays[b].hit.primID);
      normal[b] = Eigen::Vector3f(rays[b].hit.Ng_x, rays[b].hit.Ng_y, rays[b].hit.Ng_z);
    }
    if (dynamic) {
      // The dynamic scene only needs to beat the static hit, so it reuses the shortened tfar.
      for (RTCRayHit& r : rays) r.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      dynamic->intersect(rays);
      for (size_t b = 0; b < beams; ++b) {
        if (rays[b].hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
        hit_surface[b] = dynamic->surface(rays[b].hit.primID);
        normal[b] = Eigen::Vector3f(rays[b].hit.Ng_x, rays[b].hit.Ng_y, rays[b].hit.Ng_z);
      }
    }
    for (size_t b = 0; b < beams; ++b) {
      float* point = &out[4 * (static_cast<size_t>(column) * beams + b)];
      point[0] = kNoReturn;
      if (hit_surface[b].reflectivity < 0.0f) continue;
      const uint64_t ray = static_cast<uint64_t>(column) * beams + b;
      const double range = rays[b].ray.tfar;
      if (range < model_.range_min_m) continue;
      const Eigen::Vector3f dir(rays[b].ray.dir_x, rays[b].ray.dir_y, rays[b].ray.dir_z);
      const double cos_incidence = normal[b].squaredNorm() > 0.0f ? std::abs(normal[b].normalized().dot(dir)) : 1.0;
      const double rho = hit_surface[b].reflectivity;
      const double fade = 0.5 * std::pow(range / model_.range_max_m, 2.0) * (1.0 - rho * cos_incidence);
      if (dropout.chance(ray, model_.dropout + (1.0 - model_.dropout) * fade)) continue;
      const double measured = std::min(model_.range_max_m, range + model_.range_noise_m * noise.normal(ray));
      const double intensity = rho * (0.2 + 0.8 * cos_incidence) * (1.0 + 0.05 * speckle.normal(ray));
      const Eigen::Vector3d p = measured * local[b];
      point[0] = static_cast<float>(p.x());
      point[1] = static_cast<float>(p.y());
      point[2] = static_cast<float>(p.z());
      point[3] = static_cast<float>(std::clamp(intensity, 0.0, 1.0));
    }
  }
}

std::vector<float> LidarScanner::scan(const EmbreeScene& scene, const EmbreeScene* dynamic,
                                      const Eigen::Isometry3d& sensor_to_world, uint64_t frame_key) const {
  const size_t beams = cos_elevation_.size();
  std::vector<float> all(4 * raysPerScan());
  // Each revolution starts at a different fraction of an azimuth step, as a free-running sensor does.
  const double phase = toUnit(randomBits(seed_, RngStream::kAzimuthPhase, {frame_key}));
  if (dynamic && dynamic->empty()) dynamic = nullptr;
  const int steps = model_.azimuth_steps;
  std::vector<std::thread> workers;
  for (int t = 1; t < threads_; ++t) {
    workers.emplace_back([&, t] {
      scanColumns(scene, dynamic, sensor_to_world, frame_key, phase, steps * t / threads_, steps * (t + 1) / threads_,
                  all);
    });
  }
  scanColumns(scene, dynamic, sensor_to_world, frame_key, phase, 0, steps / threads_, all);
  for (std::thread& w : workers) w.join();

  std::vector<float> points;
  points.reserve(all.size() / 2);
  for (size_t i = 0; i < beams * static_cast<size_t>(steps); ++i) {
    if (std::isnan(all[4 * i])) continue;
    points.insert(points.end(), &all[4 * i], &all[4 * i] + 4);
  }
  return points;
}

}  // namespace lightloc::data::sim
