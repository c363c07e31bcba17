lightloc_shader(transpose SOURCE transpose.comp)
