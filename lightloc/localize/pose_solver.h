// Choosing a pose solver by name: the one entry point the localizer and the CLI call.
#pragma once

#include "lightloc/localize/pose_estimate.h"
#include "lightloc/localize/ransac.h"
#include "lightloc/localize/sc2pcr.h"

#include <Eigen/Core>

#include <string>
#include <string_view>

namespace lightloc::localize {

enum class SolverKind {
  kSc2Pcr,  // "sc2pcr": the reference's solver, the default
  kRansac,  // "ransac": classical 3-point RANSAC
};

// Which solver to run and the settings of each (only the chosen one's are read).
struct SolverConfig {
  SolverKind kind = SolverKind::kSc2Pcr;
  Sc2PcrConfig sc2pcr;
  RansacConfig ransac;
};

// Parses "sc2pcr" or "ransac"; throws InputError naming `field` (e.g. "--solver") otherwise.
SolverKind parseSolverKind(std::string_view name, std::string_view field = "solver");

// The name parseSolverKind accepts for `kind`.
std::string solverName(SolverKind kind);

// Runs the configured solver on correspondences `target ~ pose * source` (one per column).
PoseEstimate solvePose(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const SolverConfig& config);

}  // namespace lightloc::localize
