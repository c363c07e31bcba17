# Row-wise L2 normalisation and its backward (ops/l2norm.cpp).
lightloc_shader(l2norm_forward SOURCE l2norm.comp DEFINES BACKWARD=0)
lightloc_shader(l2norm_backward SOURCE l2norm.comp DEFINES BACKWARD=1)
