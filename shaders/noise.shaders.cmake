# Additive Gaussian noise from Philox + Box-Muller (ops/noise.cpp).
lightloc_shader(noise SOURCE noise.comp)
