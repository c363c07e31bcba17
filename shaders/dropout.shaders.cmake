# Inverted dropout with a Philox mask (ops/dropout.cpp).
lightloc_shader(dropout SOURCE dropout.comp)
