# Label-smoothing softmax cross-entropy (ops/cross_entropy.cpp).
lightloc_shader(cross_entropy_rows SOURCE cross_entropy.comp DEFINES PASS=1)
lightloc_shader(cross_entropy_finish SOURCE cross_entropy.comp DEFINES PASS=2)
