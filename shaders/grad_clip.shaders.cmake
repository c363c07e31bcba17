# Global gradient-norm clipping (ops/grad_clip.cpp), each multi-tensor pass in two variants:
# 8 tensors per dispatch, or 1 (lavapipe, or devices with few storage bindings per stage).
lightloc_shader(grad_clip_norm8 SOURCE grad_clip_norm.comp DEFINES SLOTS=8)
lightloc_shader(grad_clip_norm1 SOURCE grad_clip_norm.comp DEFINES SLOTS=1)
lightloc_shader(grad_clip_finish SOURCE grad_clip_finish.comp)
lightloc_shader(grad_clip_scale8 SOURCE grad_clip_scale.comp DEFINES SLOTS=8)
lightloc_shader(grad_clip_scale1 SOURCE grad_clip_scale.comp DEFINES SLOTS=1)
