// The street surfaces between two arc lengths of the reference route: road with lane markings,
// curbs, sidewalks and the uneven terrain out to the corridor's edge. Identical for every drive.
#pragma once

#include "lightloc/sim/street_layout.h"
#include "lightloc/sim/triangle_mesh.h"

namespace lightloc::data::sim {

// Appends the street surfaces of [s_begin, s_end] to `mesh`.
void buildStreetMesh(const StreetLayout& layout, double s_begin, double s_end, TriangleMesh& mesh);

}  // namespace lightloc::data::sim
