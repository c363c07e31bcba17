# Per-segment lower median (ops/segment_median.cpp).
lightloc_shader(segment_median SOURCE segment_median.comp)
