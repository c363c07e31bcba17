// Encoder passes over the training frames, filling the SCG buffer and the SCR cache.
#include "lightloc/train/training_features.h"

#include "base/error.h"
#include "ops/gather.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <numeric>
#include <random>

namespace lightloc::train {

namespace {

// Points of the frames of one batch, loaded on another thread while the device encodes.
std::vector<data::PointCloud> loadBatch(const TrainingSet& set, const std::vector<uint32_t>& frames) {
  std::vector<data::PointCloud> out;
  out.reserve(frames.size());
  for (uint32_t f : frames) out.push_back(set.loadPoints(f));
  return out;
}

}  // namespace

double encoderOutputRms(rt::Context& context, model::Encoder& encoder, const TrainingSet& set,
                        const model::VoxelConfig& voxels, uint32_t frames) {
  const uint64_t n = set.frames.size(), take = std::min<uint64_t>(frames, n);
  double sum_sq = 0.0;
  uint64_t count = 0;
  rt::Stream stream(context);
  for (uint64_t i = 0; i < take; ++i) {
    const uint32_t f = static_cast<uint32_t>(i * n / take);
    const data::PointCloud cloud = set.loadPoints(f);
    model::FrameBatch batch;
    batch.add(cloud.points, nullptr, set.mean, model::Augmentation{}, voxels, set.describe(f));
    ops::sparse::CoordinateManager manager(context);
    const model::EncodedBatch encoded = model::encodeBatch(stream, manager, encoder, batch, voxels);
    stream.submitAndWait();
    for (float v : encoded.descriptors.features.download()) sum_sq += double(v) * double(v);
    count += encoded.descriptors.features.numel();
  }
  return count ? std::sqrt(sum_sq / double(count)) : 0.0;
}

TrainingFeatures encodeTrainingFeatures(rt::Context& context, model::Encoder& encoder, const TrainingSet& set,
                                        const model::VoxelConfig& voxels, const FeatureConfig& config,
                                        const FeatureProgress& progress) {
  if (config.passes == 0 || config.scr_passes > config.passes) {
    throw InputError("training features: passes must be >= 1 and scr_passes <= passes");
  }
  if (config.frames_per_batch == 0 || config.max_voxels_per_frame == 0) {
    throw InputError("training features: frames_per_batch and max_voxels_per_frame must be positive");
  }
  const auto start = std::chrono::steady_clock::now();
  const uint64_t c = encoder.outChannels();
  TrainingFeatures out;
  out.pooled = std::make_unique<RowStore>(context, "scg.buffer", c, config.rows_per_chunk);
  out.descriptors = std::make_unique<RowStore>(context, "scr.descriptors", c, config.rows_per_chunk);
  // Same chunking as the descriptors so that one gather plan serves both.
  out.targets = std::make_unique<RowStore>(context, "scr.targets", 3, out.descriptors->rowsPerChunk());
  out.frame_cached.resize(set.frames.size());
  std::mt19937_64 rng(config.seed);
  const uint64_t n = set.frames.size();
  const uint64_t total = n * config.passes;
  rt::Stream stream(context);

  for (uint32_t pass = 0; pass < config.passes; ++pass) {
    std::vector<std::vector<uint32_t>> batches;
    for (uint64_t first = 0; first < n; first += config.frames_per_batch) {
      std::vector<uint32_t> b;
      for (uint64_t f = first; f < std::min<uint64_t>(n, first + config.frames_per_batch); ++f)
        b.push_back(static_cast<uint32_t>(f));
      batches.push_back(std::move(b));
    }
    std::future<std::vector<data::PointCloud>> next =
        std::async(std::launch::async, loadBatch, std::cref(set), batches[0]);
    for (size_t bi = 0; bi < batches.size(); ++bi) {
      const std::vector<uint32_t>& frames = batches[bi];
      std::vector<data::PointCloud> clouds = next.get();
      if (bi + 1 < batches.size()) next = std::async(std::launch::async, loadBatch, std::cref(set), batches[bi + 1]);
      model::FrameBatch batch;
      for (size_t i = 0; i < frames.size(); ++i) {
        const model::Augmentation aug = model::drawAugmentation(config.augment, rng);
        batch.add(clouds[i].points, &set.frames[frames[i]].sensor_to_world, set.mean, aug, voxels,
                  set.describe(frames[i]), config.coordinate_scale);
      }
      ops::sparse::CoordinateManager manager(context);
      model::EncodedBatch encoded = [&] {
        try {
          return model::encodeBatch(stream, manager, encoder, batch, voxels);
        } catch (const InputError& e) {
          // The voxelizer counts rows across the batch: name the frames (and files) the row is in.
          std::string names;
          for (uint32_t f : frames) {
            const TrainingFrame& tf = set.frames[f];
            names += (names.empty() ? "" : "; ") + set.describe(f) + " (" +
                     set.sequences[tf.sequence].frame(tf.index).file.string() + ")";
          }
          throw InputError("training batch of " + names + ": " + e.what());
        }
      }();
      const ops::Tensor pooled = ops::sparse::globalPool(stream, encoded.descriptors, config.pooling);
      // One row at a time: a single row never straddles a chunk, so pooled rows stay contiguous.
      const uint64_t first_pooled = out.pooled->rows();
      for (size_t i = 0; i < frames.size(); ++i) {
        out.pooled->append(stream, pooled.rowSlice(i, 1));
        out.pooled_frame.push_back(frames[i]);
      }
      if (pass < config.scr_passes) {
        // A random subset of each frame's voxels, kept frame after frame.
        std::vector<int32_t> pick;
        std::vector<uint64_t> frame_first, frame_rows;
        for (size_t i = 0; i < frames.size(); ++i) {
          const uint64_t lo = encoded.frame_offsets[i], hi = encoded.frame_offsets[i + 1];
          std::vector<int32_t> rows(hi - lo);
          std::iota(rows.begin(), rows.end(), static_cast<int32_t>(lo));
          std::shuffle(rows.begin(), rows.end(), rng);
          rows.resize(std::min<uint64_t>(rows.size(), config.max_voxels_per_frame));
          std::sort(rows.begin(), rows.end());
          frame_first.push_back(pick.size());
          frame_rows.push_back(rows.size());
          pick.insert(pick.end(), rows.begin(), rows.end());
        }
        const ops::GatherIndex index =
            ops::GatherIndex::build(context, "scr.cache_pick", pick, encoded.descriptors.rows());
        ops::Tensor desc(context, "scr.cache_descriptors", pick.size(), c);
        ops::Tensor targ(context, "scr.cache_targets", pick.size(), 3);
        ops::gatherRows(stream, encoded.descriptors.features, index, desc);
        ops::gatherRows(stream, encoded.world_points, index, targ);
        for (size_t i = 0; i < frames.size(); ++i) {
          if (frame_rows[i] == 0) continue;
          CachedFrame entry;
          entry.frame = frames[i];
          entry.pooled_row = static_cast<uint32_t>(first_pooled + i);
          entry.first_row = out.descriptors->append(stream, desc.rowSlice(frame_first[i], frame_rows[i]));
          const uint64_t t = out.targets->append(stream, targ.rowSlice(frame_first[i], frame_rows[i]));
          if (t != entry.first_row) throw Error("training features: descriptor and target stores diverged");
          entry.rows = static_cast<uint32_t>(frame_rows[i]);
          out.frame_cached[frames[i]].push_back(static_cast<uint32_t>(out.cached.size()));
          out.cached.push_back(entry);
        }
      }
      stream.submitAndWait();
      out.encoded_frames += frames.size();
      if (progress) progress(out.encoded_frames, total);
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace lightloc::train
