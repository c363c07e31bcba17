// Ridge probes from the regressor's inputs to its targets, in double precision on the host.
#include "lightloc/train/descriptor_probe.h"

#include "base/error.h"
#include "lightloc/model/frame_input.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/train/kmeans.h"
#include "ops/sparse/coordinate_manager.h"
#include "runtime/stream.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <set>

namespace lightloc::train {

namespace {

// The feature vector of one row for a probe: an intercept, then optionally the LiDAR point and the
// descriptor.
struct FeatureSpec {
  bool lidar = false;
  bool descriptor = false;
  int width(uint64_t channels) const { return 1 + (lidar ? 3 : 0) + (descriptor ? int(channels) : 0); }
};

void fillFeatures(const ProbeRows& rows, std::size_t r, const FeatureSpec& spec, Eigen::VectorXd& x) {
  x.resize(spec.width(rows.channels));
  int k = 0;
  x[k++] = 1.0;
  if (spec.lidar) {
    for (int i = 0; i < 3; ++i) x[k++] = rows.lidar[r][i];
  }
  if (spec.descriptor) {
    const float* d = rows.descriptor.data() + r * rows.channels;
    for (uint64_t c = 0; c < rows.channels; ++c) x[k++] = d[c];
  }
}

// Ridge solution W (width x 3) of the normal equations; the intercept (column 0) and the first
// `free` columns are not penalised.
Eigen::MatrixXd solveRidge(Eigen::MatrixXd xtx, const Eigen::MatrixXd& xty, int free, double ridge) {
  const int n = static_cast<int>(xtx.rows());
  double mean_diag = 0.0;
  for (int i = free; i < n; ++i) mean_diag += xtx(i, i);
  mean_diag = n > free ? mean_diag / (n - free) : 0.0;
  const double lambda = ridge * std::max(mean_diag, 1e-12);
  for (int i = free; i < n; ++i) xtx(i, i) += lambda;
  for (int i = 0; i < free; ++i) xtx(i, i) += 1e-9 * std::max(1.0, xtx(i, i));  // empty classes stay solvable
  return xtx.ldlt().solve(xty);
}

// Per-class ridge: class c's rows fit their own W_c (block-diagonal "class x features").
std::vector<Eigen::Vector3d> perClassRidge(const ProbeRows& train, const ProbeRows& eval, uint32_t classes,
                                           const FeatureSpec& spec, double ridge, std::vector<Eigen::Vector3d>* fit) {
  const int w = spec.width(train.channels);
  std::vector<Eigen::MatrixXd> xtx(classes, Eigen::MatrixXd::Zero(w, w)), xty(classes, Eigen::MatrixXd::Zero(w, 3));
  Eigen::VectorXd x;
  for (std::size_t r = 0; r < train.rows(); ++r) {
    fillFeatures(train, r, spec, x);
    const uint32_t c = train.true_class[r];
    xtx[c].selfadjointView<Eigen::Lower>().rankUpdate(x);
    xty[c] += x * train.target[r].transpose();
  }
  std::vector<Eigen::MatrixXd> weights(classes);
  for (uint32_t c = 0; c < classes; ++c) {
    xtx[c] = xtx[c].selfadjointView<Eigen::Lower>();
    weights[c] = solveRidge(xtx[c], xty[c], 1, ridge);
  }
  auto predict = [&](const ProbeRows& rows) {
    std::vector<Eigen::Vector3d> out(rows.rows());
    Eigen::VectorXd f;
    for (std::size_t r = 0; r < rows.rows(); ++r) {
      fillFeatures(rows, r, spec, f);
      out[r] = (weights[rows.true_class[r]].transpose() * f);
    }
    return out;
  };
  if (fit) *fit = predict(train);
  return predict(eval);
}

// Global ridge on [class one-hot (free), descriptor].
std::vector<Eigen::Vector3d> oneHotRidge(const ProbeRows& train, const ProbeRows& eval, uint32_t classes, double ridge,
                                         std::vector<Eigen::Vector3d>* fit) {
  const int w = int(classes + train.channels);
  Eigen::MatrixXd xtx = Eigen::MatrixXd::Zero(w, w), xty = Eigen::MatrixXd::Zero(w, 3);
  auto features = [&](const ProbeRows& rows, std::size_t r, Eigen::VectorXd& x) {
    x.setZero(w);
    x[rows.true_class[r]] = 1.0;
    const float* d = rows.descriptor.data() + r * rows.channels;
    for (uint64_t c = 0; c < rows.channels; ++c) x[classes + c] = d[c];
  };
  Eigen::VectorXd x;
  for (std::size_t r = 0; r < train.rows(); ++r) {
    features(train, r, x);
    xtx.selfadjointView<Eigen::Lower>().rankUpdate(x);
    xty += x * train.target[r].transpose();
  }
  xtx = xtx.selfadjointView<Eigen::Lower>();
  const Eigen::MatrixXd weights = solveRidge(xtx, xty, int(classes), ridge);
  auto predict = [&](const ProbeRows& rows) {
    std::vector<Eigen::Vector3d> out(rows.rows());
    Eigen::VectorXd f;
    for (std::size_t r = 0; r < rows.rows(); ++r) {
      features(rows, r, f);
      out[r] = weights.transpose() * f;
    }
    return out;
  };
  if (fit) *fit = predict(train);
  return predict(eval);
}

// Each row predicted by the mean target of its group (frame or class) in `fit_rows`.
std::vector<Eigen::Vector3d> groupMean(const ProbeRows& fit_rows, const ProbeRows& rows,
                                       const std::vector<uint32_t>& fit_group, const std::vector<uint32_t>& group) {
  const uint32_t groups = 1 + std::max(fit_group.empty() ? 0u : *std::max_element(fit_group.begin(), fit_group.end()),
                                       group.empty() ? 0u : *std::max_element(group.begin(), group.end()));
  std::vector<Eigen::Vector3d> sum(groups, Eigen::Vector3d::Zero());
  std::vector<double> count(groups, 0.0);
  for (std::size_t r = 0; r < fit_rows.rows(); ++r) {
    sum[fit_group[r]] += fit_rows.target[r];
    count[fit_group[r]] += 1.0;
  }
  std::vector<Eigen::Vector3d> out(rows.rows());
  for (std::size_t r = 0; r < rows.rows(); ++r) {
    const uint32_t g = group[r];
    out[r] = count[g] > 0 ? Eigen::Vector3d(sum[g] / count[g]) : Eigen::Vector3d::Zero();
  }
  return out;
}

// Nearest-neighbour memorisation probe: each row takes the target of the training row of the same
// class with the nearest descriptor (L2), never one of its own frame when `exclude_same_frame`
// (rows of the training set itself). It asks whether a descriptor recognises a place seen from
// another viewpoint, which a regressor that memorises the scene relies on.
std::vector<Eigen::Vector3d> nearestDescriptor(const ProbeRows& train, const ProbeRows& query, uint32_t classes,
                                               bool exclude_same_frame) {
  const auto channels = static_cast<Eigen::Index>(train.channels);
  std::vector<std::vector<std::size_t>> train_rows(classes), query_rows(classes);
  for (std::size_t r = 0; r < train.rows(); ++r) train_rows[train.true_class[r]].push_back(r);
  for (std::size_t r = 0; r < query.rows(); ++r) query_rows[query.true_class[r]].push_back(r);
  std::vector<Eigen::Vector3d> out(query.rows(), Eigen::Vector3d::Zero());
  auto matrixOf = [&](const ProbeRows& rows, const std::vector<std::size_t>& index) {
    Eigen::MatrixXf m(channels, static_cast<Eigen::Index>(index.size()));
    for (std::size_t i = 0; i < index.size(); ++i)
      m.col(static_cast<Eigen::Index>(i)) =
          Eigen::Map<const Eigen::VectorXf>(rows.descriptor.data() + index[i] * rows.channels, channels);
    return m;
  };
  for (uint32_t c = 0; c < classes; ++c) {
    if (train_rows[c].empty() || query_rows[c].empty()) continue;
    const Eigen::MatrixXf t = matrixOf(train, train_rows[c]);
    const Eigen::VectorXf t_norm = t.colwise().squaredNorm().transpose();
    constexpr std::size_t kBlock = 512;
    for (std::size_t b = 0; b < query_rows[c].size(); b += kBlock) {
      const std::vector<std::size_t> block(query_rows[c].begin() + long(b),
                                           query_rows[c].begin() + long(std::min(b + kBlock, query_rows[c].size())));
      const Eigen::MatrixXf q = matrixOf(query, block);
      // |t|^2 - 2 t.q per (train, query); |q|^2 is the same for every candidate of a query.
      const Eigen::MatrixXf d = (-2.0f * (t.transpose() * q)).colwise() + t_norm;
      for (std::size_t j = 0; j < block.size(); ++j) {
        float best = std::numeric_limits<float>::infinity();
        std::size_t best_row = train_rows[c].front();
        for (Eigen::Index i = 0; i < d.rows(); ++i) {
          const std::size_t row = train_rows[c][static_cast<std::size_t>(i)];
          if (exclude_same_frame && train.frame[row] == query.frame[block[j]]) continue;
          if (d(i, static_cast<Eigen::Index>(j)) < best) {
            best = d(i, static_cast<Eigen::Index>(j));
            best_row = row;
          }
        }
        out[block[j]] = train.target[best_row];
      }
    }
  }
  return out;
}

// Share of occupied stride-1 voxels per stride-8 cell of a scan (as the encoder voxelizes it:
// optional z flip, floor; the pooled LiDAR points live in the same frame).
std::map<std::array<int64_t, 3>, float> cellOccupancy(const std::vector<Eigen::Vector4f>& points,
                                                      const model::VoxelConfig& voxels) {
  std::set<std::array<int64_t, 3>> occupied;
  for (const Eigen::Vector4f& p : points) {
    const float z = voxels.flip_z ? -p.z() : p.z();
    occupied.insert({static_cast<int64_t>(std::floor(p.x() / voxels.voxel_size)),
                     static_cast<int64_t>(std::floor(p.y() / voxels.voxel_size)),
                     static_cast<int64_t>(std::floor(z / voxels.voxel_size))});
  }
  std::map<std::array<int64_t, 3>, float> cells;
  for (const auto& v : occupied) {
    cells[{v[0] >> 3, v[1] >> 3, v[2] >> 3}] += 1.0f / 64.0f;  // arithmetic shift = floor(v / 8)
  }
  return cells;
}

// The same rows with the reference occupancy context in place of the encoder's descriptor.
ProbeRows withContextAsDescriptor(const ProbeRows& rows) {
  ProbeRows out = rows;
  out.channels = ProbeRows::kContextChannels;
  out.descriptor = rows.context;
  return out;
}

}  // namespace

std::vector<Eigen::Vector3d> nearestNeighbourTargets(const ProbeRows& train, const ProbeRows& query, uint32_t classes,
                                                     bool use_context, bool exclude_same_frame, SearchClasses search) {
  ProbeRows t = use_context ? withContextAsDescriptor(train) : train;
  ProbeRows q = use_context ? withContextAsDescriptor(query) : query;
  if (search == SearchClasses::kPredicted) q.true_class = q.predicted_class;
  if (search == SearchClasses::kAll) {
    std::fill(t.true_class.begin(), t.true_class.end(), 0u);
    std::fill(q.true_class.begin(), q.true_class.end(), 0u);
  }
  return nearestDescriptor(t, q, classes, exclude_same_frame);
}

ProbeScore scorePredictions(const std::vector<Eigen::Vector3d>& predicted, const std::vector<Eigen::Vector3d>& target) {
  if (predicted.size() != target.size()) throw Error("scorePredictions: sizes differ");
  ProbeScore s;
  if (target.empty()) {
    s.l1 = s.median_error = s.within_2m = std::nan("");
    return s;
  }
  std::vector<double> errors;
  double within = 0.0;
  for (std::size_t r = 0; r < target.size(); ++r) {
    const Eigen::Vector3d d = predicted[r] - target[r];
    s.l1 += d.cwiseAbs().sum();
    errors.push_back(d.norm());
    within += d.norm() <= 2.0 ? 1.0 : 0.0;
  }
  s.l1 /= double(target.size());
  s.within_2m = within / double(target.size());
  std::nth_element(errors.begin(), errors.begin() + long(errors.size() / 2), errors.end());
  s.median_error = errors[errors.size() / 2];
  return s;
}

ProbeRows collectProbeRows(rt::Context& context, model::LightLocModel& model, const ProbeFrameLoader& load,
                           const std::vector<Eigen::Isometry3d>& poses, uint32_t voxels_per_frame, uint64_t seed,
                           const std::function<void(std::size_t, std::size_t)>& progress) {
  if (voxels_per_frame == 0) throw InputError("probe: voxels per frame must be at least 1");
  ProbeRows rows;
  rows.channels = model.encoder().outChannels();
  const float scale = model.config().coordinate_scale;
  rt::Stream stream(context);
  std::mt19937_64 rng(seed);
  Eigen::MatrixX3d centres(static_cast<Eigen::Index>(model.centres.size()), 3);
  for (std::size_t c = 0; c < model.centres.size(); ++c)
    centres.row(static_cast<Eigen::Index>(c)) = model.centres[c].transpose();
  for (std::size_t f = 0; f < poses.size(); ++f) {
    const std::vector<Eigen::Vector4f> points = load(f);
    model::FrameBatch batch;
    batch.add(points, &poses[f], model.mean, {}, model.config().voxels, "probe frame " + std::to_string(f), scale);
    ops::sparse::CoordinateManager manager(context);
    const model::EncodedBatch encoded =
        model::encodeBatch(stream, manager, model.encoder(), batch, model.config().voxels);
    stream.submitAndWait();
    const model::Prediction prediction = model::predict(stream, model, encoded);
    stream.submitAndWait();
    const std::vector<float> descriptors = encoded.descriptors.features.download();
    const std::vector<float> lidar = encoded.lidar_points.download();
    const std::vector<float> world = encoded.world_points.download();
    const uint32_t predicted_class =
        model::classConfidence(prediction.logits.download(), 1, model.classes()).at(0).first;
    const std::vector<float> predicted = model.config().regressor_kind == model::RegressorKind::kMemory
                                             ? model::memoryCoordinates(model, descriptors, predicted_class)
                                             : prediction.coordinates.download();
    const std::size_t n = lidar.size() / 3;
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::shuffle(order.begin(), order.end(), rng);
    order.resize(std::min<std::size_t>(n, voxels_per_frame));
    const auto cls = static_cast<uint32_t>(nearestCentre(centres, poses[f].translation() - model.mean));
    const std::map<std::array<int64_t, 3>, float> occupancy = cellOccupancy(points, model.config().voxels);
    const double cell_m = 8.0 * model.config().voxels.voxel_size;
    for (const std::size_t r : order) {
      rows.frame.push_back(static_cast<uint32_t>(f));
      rows.true_class.push_back(cls);
      rows.predicted_class.push_back(predicted_class);
      rows.descriptor.insert(rows.descriptor.end(), descriptors.begin() + long(r * rows.channels),
                             descriptors.begin() + long((r + 1) * rows.channels));
      rows.lidar.emplace_back(lidar[3 * r], lidar[3 * r + 1], lidar[3 * r + 2]);
      rows.target.emplace_back(world[3 * r] * scale, world[3 * r + 1] * scale, world[3 * r + 2] * scale);
      rows.model.emplace_back(predicted[3 * r], predicted[3 * r + 1], predicted[3 * r + 2]);
      const std::array<int64_t, 3> cell = {static_cast<int64_t>(std::floor(lidar[3 * r] / cell_m)),
                                           static_cast<int64_t>(std::floor(lidar[3 * r + 1] / cell_m)),
                                           static_cast<int64_t>(std::floor(lidar[3 * r + 2] / cell_m))};
      for (int64_t dz = -1; dz <= 1; ++dz)
        for (int64_t dy = -2; dy <= 2; ++dy)
          for (int64_t dx = -2; dx <= 2; ++dx) {
            const auto it = occupancy.find({cell[0] + dx, cell[1] + dy, cell[2] + dz});
            rows.context.push_back(it == occupancy.end() ? 0.0f : it->second);
          }
    }
    if (progress) progress(f + 1, poses.size());
  }
  return rows;
}

std::vector<ProbeResult> runProbes(const ProbeRows& train, const ProbeRows& test, uint32_t classes, double ridge) {
  std::vector<ProbeResult> results;
  std::vector<Eigen::Vector3d> fit;
  // The frame constant is an oracle on either set: each frame's own mean target.
  results.push_back({"per-frame constant (oracle)", "each frame's own mean target",
                     scorePredictions(groupMean(train, train, train.frame, train.frame), train.target),
                     scorePredictions(groupMean(test, test, test.frame, test.frame), test.target)});
  results.push_back({"per-class constant", "training rows of the class",
                     scorePredictions(groupMean(train, train, train.true_class, train.true_class), train.target),
                     scorePredictions(groupMean(train, test, train.true_class, test.true_class), test.target)});
  {
    const auto t = oneHotRidge(train, test, classes, ridge, &fit);
    results.push_back({"[class one-hot, descriptor]", "ridge", scorePredictions(fit, train.target),
                       scorePredictions(t, test.target)});
  }
  const std::pair<const char*, FeatureSpec> specs[] = {
      {"class x (1, LiDAR point)", {true, false}},
      {"class x (1, descriptor)", {false, true}},
      {"class x (1, LiDAR point, descriptor)", {true, true}},
  };
  for (const auto& [name, spec] : specs) {
    const auto t = perClassRidge(train, test, classes, spec, ridge, &fit);
    results.push_back({name, "ridge per class", scorePredictions(fit, train.target), scorePredictions(t, test.target)});
  }
  results.push_back({"nearest descriptor in class (memorisation)", "training rows; train column: other frames only",
                     scorePredictions(nearestDescriptor(train, train, classes, true), train.target),
                     scorePredictions(nearestDescriptor(train, test, classes, false), test.target)});
  {
    const ProbeRows train_context = withContextAsDescriptor(train), test_context = withContextAsDescriptor(test);
    const auto t = perClassRidge(train_context, test_context, classes, {true, true}, ridge, &fit);
    results.push_back({"class x (1, LiDAR point, occupancy context)", "ridge per class; the hand-made reference",
                       scorePredictions(fit, train.target), scorePredictions(t, test.target)});
    results.push_back({"nearest occupancy context in class", "the hand-made reference; train: other frames only",
                       scorePredictions(nearestDescriptor(train_context, train_context, classes, true), train.target),
                       scorePredictions(nearestDescriptor(train_context, test_context, classes, false), test.target)});
  }
  results.push_back({"trained regressor (the model)", "the model's SCR training",
                     scorePredictions(train.model, train.target), scorePredictions(test.model, test.target)});
  return results;
}

}  // namespace lightloc::train
