# BatchNorm1d: statistics, elementwise passes and folding into a Linear (ops/batchnorm.cpp).
lightloc_shader(batchnorm_sum SOURCE batchnorm_reduce.comp DEFINES MODE=0)
lightloc_shader(batchnorm_centered_squares SOURCE batchnorm_reduce.comp DEFINES MODE=1)
lightloc_shader(batchnorm_grad_sums SOURCE batchnorm_reduce.comp DEFINES MODE=2)
lightloc_shader(batchnorm_finalize SOURCE batchnorm_finalize.comp)
lightloc_shader(batchnorm_forward SOURCE batchnorm_apply.comp DEFINES BACKWARD=0)
lightloc_shader(batchnorm_backward SOURCE batchnorm_apply.comp DEFINES BACKWARD=1)
lightloc_shader(batchnorm_fold SOURCE batchnorm_fold.comp)
