# Feature-wise linear modulation and its backward (ops/film.cpp).
lightloc_shader(film SOURCE film.comp)
