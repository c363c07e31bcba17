# tools/convert_checkpoint.py: the C++ round trip (GPU, lavapipe) and the converter's own checks.
# The Python steps need torch and numpy: Debian's python3-torch lives under /usr/bin/python3,
# which may not be the first python3 on PATH (pyenv, conda), so fall back to it when the one
# FindPython picked cannot import torch.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
set(torch_python ${Python3_EXECUTABLE})
execute_process(COMMAND ${torch_python} -c "import torch, numpy" RESULT_VARIABLE no_torch OUTPUT_QUIET ERROR_QUIET)
if(no_torch AND EXISTS /usr/bin/python3)
  set(torch_python /usr/bin/python3)
  execute_process(COMMAND ${torch_python} -c "import torch, numpy" RESULT_VARIABLE no_torch OUTPUT_QUIET ERROR_QUIET)
endif()
if(no_torch)
  # The tests still run, and fail naming the missing module.
  message(WARNING "no python3 here imports torch and numpy (scripts/install-deps.sh installs python3-torch); "
                  "the converter tests will fail")
endif()

lightloc_add_test(lightloc_converter_tests
  SOURCES converter_test.cpp
  LIBS lightloc_model
  GPU)
target_compile_definitions(lightloc_converter_tests PRIVATE LIGHTLOC_TORCH_PYTHON="${torch_python}")

# One ctest test per test case of converter_test.py (CPU only).
foreach(check FullWidthInference Refusals CommandLine Inputs)
  add_test(NAME converter.${check}
           COMMAND ${torch_python} ${CMAKE_CURRENT_SOURCE_DIR}/converter_test.py -v ${check}Test)
  set_tests_properties(converter.${check} PROPERTIES TIMEOUT 300)
  lightloc_label_tests(cpu E2E TESTS converter.${check})
endforeach()
