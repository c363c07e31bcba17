# Row gather and its deterministic scatter-add backward (ops/gather.cpp).
lightloc_shader(gather_rows SOURCE gather.comp DEFINES SCATTER=0)
lightloc_shader(scatter_add_rows SOURCE gather.comp DEFINES SCATTER=1)
