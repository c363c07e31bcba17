// Shared helpers for every compute shader.
#ifndef LIGHTLOC_COMMON_GLSL
#define LIGHTLOC_COMMON_GLSL

// Workgroup grids longer than maxComputeWorkGroupCount[1] are folded into z by the runtime
// (runtime/stream.cpp, foldGroups); this recovers the logical y index. Groups past the logical
// count exist only as padding of the fold and must return at once.
uint logicalGroupY() { return gl_WorkGroupID.y + gl_WorkGroupID.z * gl_NumWorkGroups.y; }

// Same folding for 1-D grids dispatched along x and y: logical index of the workgroup.
uint logicalGroupLinear() { return gl_WorkGroupID.x + gl_NumWorkGroups.x * (gl_WorkGroupID.y + gl_WorkGroupID.z * gl_NumWorkGroups.y); }

#endif
