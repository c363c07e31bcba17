// Tiny synthetic pre-training scenes for the backbone tests: points on a jittered ground plane and
// the faces of a few boxes, seen within 20 m from poses driven along x (frames made in memory).
#pragma once

#include "lightloc/train/backbone_trainer.h"

#include <cstdint>
#include <string>

namespace lightloc::train {

// A scene named `name` of `frames` scans of the street of seed `seed`.
BackboneScene syntheticScene(const std::string& name, uint64_t seed, size_t frames);

}  // namespace lightloc::train
