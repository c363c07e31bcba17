// Training Part 2 of the hierarchical sample classification (paper Sec. 3.2): after the level-1
// classifier has learnt the k1 regions, the level-2 head learns the k2 sub-regions inside them
// from the same SCG feature buffer, each row conditioned on the trained level-1 classifier's
// softmax probabilities of that row. Same recipe as SCG (ScgTrainer: CE with label smoothing,
// AdamW under the one-cycle schedule).
#pragma once

#include "lightloc/model/classifier_head.h"
#include "lightloc/model/hierarchical_head.h"
#include "lightloc/train/row_store.h"
#include "lightloc/train/scg_trainer.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace lightloc::train {

// Runs `level1` in inference mode over every row of `pooled` and returns a new store whose rows
// are [softmax probabilities (k1) | pooled row (C)], the level-2 head's input, in the same order.
std::unique_ptr<RowStore> conditionedBuffer(rt::Context& context, model::ClassifierHead& level1,
                                            const RowStore& pooled);

// What Part 2 training did: one JSON line per epoch (as SCG's) and the wall time of the stage
// (conditioning pass included).
struct FineTrainingResult {
  nlohmann::json epochs = nlohmann::json::array();
  double seconds = 0.0;
  double final_accuracy = 0.0;
};

// Trains `head` (not owned) for config.epochs on `pooled` with level-2 labels in [0, k2) per
// buffer row; `level1` must be trained already. `step_done(done, total, loss)` reports progress.
FineTrainingResult trainFineClassifier(rt::Context& context, model::ClassifierHead& level1,
                                       model::HierarchicalHead& head, const RowStore& pooled,
                                       std::vector<int32_t> level2_labels, const ScgConfig& config,
                                       const std::function<void(uint64_t, uint64_t, double)>& step_done = {});

}  // namespace lightloc::train
