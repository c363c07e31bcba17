# ReLU forward and backward (ops/activation.cpp).
lightloc_shader(activation SOURCE activation.comp)
