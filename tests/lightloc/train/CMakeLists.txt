lightloc_add_test(lightloc_train_tests
  SOURCES kmeans_test.cpp
  LIBS lightloc_train)
