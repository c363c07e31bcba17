# Column concatenation and column slices (ops/concat.cpp).
lightloc_shader(concat_join SOURCE concat.comp DEFINES JOIN=1)
lightloc_shader(concat_slice SOURCE concat.comp DEFINES JOIN=0)
