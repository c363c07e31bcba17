# Raw Philox-4x32-10 words (ops/philox.cpp).
lightloc_shader(philox_bits SOURCE philox_bits.comp)
