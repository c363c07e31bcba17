# Per-segment pooling (ops/segment_pool.cpp).
lightloc_shader(segment_pool_sum SOURCE segment_pool.comp DEFINES MODE=0)
lightloc_shader(segment_pool_mean SOURCE segment_pool.comp DEFINES MODE=1)
lightloc_shader(segment_pool_max SOURCE segment_pool.comp DEFINES MODE=2)
lightloc_shader(segment_pool_backward_sum SOURCE segment_pool_backward.comp DEFINES MODE=0)
lightloc_shader(segment_pool_backward_mean SOURCE segment_pool_backward.comp DEFINES MODE=1)
lightloc_shader(segment_pool_backward_max SOURCE segment_pool_backward.comp DEFINES MODE=2)
