# lightloc_train: label generation and head training. Add new trainers to the source list.
set(LIGHTLOC_TRAIN_SOURCES
  kmeans.cpp
  kmeans_hierarchical.cpp
  scr_step.cpp
  rsd.cpp
  row_store.cpp
  frame_screening.cpp
  training_set.cpp
  data_fingerprint.cpp
  training_features.cpp
  scg_trainer.cpp
  scr_trainer.cpp
  scr_shared_step.cpp
  training_checkpoint.cpp
  scene_training.cpp
  scene_training_phases.cpp
  scene_map_training.cpp
  fine_classification.cpp
  backbone_trainer.cpp
  backbone_step.cpp
  frame_prefetch.cpp
  gradient_staging.cpp
  backbone_checkpoint.cpp
  descriptor_probe.cpp
)
add_library(lightloc_train STATIC ${LIGHTLOC_TRAIN_SOURCES})
target_link_libraries(lightloc_train PUBLIC lightloc_headers lightloc_model lightloc_data lightloc_parallel)
target_link_libraries(lightloc INTERFACE lightloc_train)
