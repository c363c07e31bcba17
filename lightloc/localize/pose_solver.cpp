// Solver selection by name.
#include "lightloc/localize/pose_solver.h"

#include "base/error.h"

namespace lightloc::localize {

SolverKind parseSolverKind(std::string_view name, std::string_view field) {
  if (name == "sc2pcr") return SolverKind::kSc2Pcr;
  if (name == "ransac") return SolverKind::kRansac;
  throw InputError(std::string(field) + ": unknown pose solver '" + std::string(name) +
                   "' (expected 'sc2pcr' or 'ransac')");
}

std::string solverName(SolverKind kind) { return kind == SolverKind::kRansac ? "ransac" : "sc2pcr"; }

PoseEstimate solvePose(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const SolverConfig& config) {
  if (config.kind == SolverKind::kRansac) return solveRansac(source, target, config.ransac);
  return solveSc2Pcr(source, target, config.sc2pcr);
}

}  // namespace lightloc::localize
