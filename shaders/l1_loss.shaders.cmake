# L1 regression loss (ops/l1_loss.cpp).
lightloc_shader(l1_loss_rows SOURCE l1_loss.comp DEFINES PASS=1)
lightloc_shader(l1_loss_finish SOURCE l1_loss.comp DEFINES PASS=2)
