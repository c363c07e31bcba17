// Tiny synthetic pre-training scenes for the backbone tests: points on a jittered ground plane and
// the faces of a few boxes, seen within 20 m from poses driven along x (frames made in memory).
#pragma once

#include "lightloc/train/backbone_trainer.h"

#include <cstdint>
#include <string>

namespace lightloc::train {

// A scene named `name` of `frames` scans of the street of seed `seed`.
BackboneScene syntheticScene(const std::string& name, uint64_t seed, size_t frames);

// The tests' tiny pre-training run: encoder widths 4-16, one head block, 64 voxels per frame, a
// learning rate that moves tiny widths (3e-2), fixed seeds.
BackboneConfig tinyBackboneConfig(uint32_t epochs, uint32_t steps_per_epoch, uint32_t frames_per_step);

}  // namespace lightloc::train
