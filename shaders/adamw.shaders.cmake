# AdamW (ops/adamw.cpp): 8 parameter tensors per dispatch (24 storage buffers) on GPUs that allow
# it, else 1 (lavapipe, where the slot switch costs more than dispatches; see ops/grad_clip.h).
lightloc_shader(adamw8 SOURCE adamw.comp DEFINES SLOTS=8)
lightloc_shader(adamw1 SOURCE adamw.comp DEFINES SLOTS=1)
