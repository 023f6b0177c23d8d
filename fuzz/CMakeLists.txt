# Fuzz targets (docs/robustness.md).  Each fuzz_<target>.c defines
# LLVMFuzzerTestOneInput; it is linked twice:
#  - with regression_driver.c into fuzz_<target>_regression, built by any compiler and
#    run by ctest over fuzz/corpus/<target>/ (seeds and every crasher ever found);
#  - with libFuzzer into fuzz_<target> when STM_FUZZ is ON (clang only; the whole
#    build then carries -fsanitize=fuzzer-no-link, see the top CMakeLists.txt).
find_package(ZLIB REQUIRED)
set(STM_FUZZ_TARGETS decode random_access roundtrip)

foreach(target IN LISTS STM_FUZZ_TARGETS)
  if(STM_BUILD_TESTS)
    add_executable(fuzz_${target}_regression fuzz_${target}.c regression_driver.c)
    target_link_libraries(fuzz_${target}_regression PRIVATE stm::stm_static ZLIB::ZLIB m)
    # The decoding targets also replay the golden files of tests/data/.
    set(_inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
    if(NOT target STREQUAL "roundtrip")
      list(APPEND _inputs ${PROJECT_SOURCE_DIR}/tests/data)
    endif()
    add_test(NAME fuzz_regression_${target} COMMAND fuzz_${target}_regression ${_inputs})
    set_tests_properties(fuzz_regression_${target} PROPERTIES
      ENVIRONMENT "OPENBLAS_NUM_THREADS=1" LABELS fuzz)
  endif()
  if(STM_FUZZ)
    add_executable(fuzz_${target} fuzz_${target}.c)
    target_link_libraries(fuzz_${target} PRIVATE stm::stm_static ZLIB::ZLIB m)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
