find_package(Catch2 2 REQUIRED)
find_package(ZLIB REQUIRED)
include(Catch)

# One executable for the C API tests; each file holds the tests of one property area.
add_executable(stm_tests
  test_main.cpp
  test_support.cpp
  test_api.cpp
  test_roundtrip.cpp
  test_container.cpp
  test_metrics.cpp
  test_normal_error.cpp
  test_placement.cpp
  test_mesh.cpp
  test_anim_io.cpp
  test_segmentation.cpp
  test_range_coder.cpp
  test_traj.cpp
  test_conn_codec.cpp
  test_conn_traversal.cpp
  test_conn_order.cpp
  test_quadratic.cpp
  test_arrays.cpp
  test_array_model.cpp
  test_visual_default.cpp
)
target_link_libraries(stm_tests PRIVATE stm::stm_static stm_anim_io Catch2::Catch2 ZLIB::ZLIB)
# The white-box tests include internal headers.
target_include_directories(stm_tests PRIVATE ${PROJECT_SOURCE_DIR}/libstm/src)
# STM_EXPERIMENTAL in every file of the suite, so that stm_param is one type in all of
# them (test_traj.cpp tests the experimental knobs).
target_compile_definitions(stm_tests PRIVATE STM_SHARED_DATA_DIR="${STM_SHARED_DATA_DIR}"
                           STM_EXPERIMENTAL)
# -w NoTests: a test whose name ctest cannot pass back exactly (a ';' is a CMake list
# separator and cuts it) fails instead of running nothing and passing.
catch_discover_tests(stm_tests EXTRA_ARGS -w NoTests)

# The public header is strict C99 (compile-only check).
add_library(stm_header_c99 OBJECT header_c99.c)
target_include_directories(stm_header_c99 PRIVATE ${PROJECT_SOURCE_DIR}/libstm/include)
target_compile_options(stm_header_c99 PRIVATE -std=c99 -pedantic-errors -Wall -Wextra -Werror)
# ... and so is its experimental part.
add_library(stm_header_c99_experimental OBJECT header_c99.c)
target_include_directories(stm_header_c99_experimental PRIVATE ${PROJECT_SOURCE_DIR}/libstm/include)
target_compile_definitions(stm_header_c99_experimental PRIVATE STM_EXPERIMENTAL)
target_compile_options(stm_header_c99_experimental PRIVATE -std=c99 -pedantic-errors -Wall -Wextra -Werror)

if(TARGET stm_shared)
  add_test(NAME exported_symbols_have_stm_prefix
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_exports.sh $<TARGET_FILE:stm_shared>)
  add_test(NAME install_and_consumer_build
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/consumer_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
endif()

# End-to-end test of the stm tool (needs bash and python3).
if(TARGET stm)
  add_test(NAME stm_cli
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:stm> ${STM_SHARED_DATA_DIR}
            ${CMAKE_CURRENT_SOURCE_DIR}/data)
  # Under ulimit -v every encode and decode ends with exit 0 or "out of memory", with
  # OpenBLAS's threads or not (issue 19 row 10, tools/cli_blas.c); 77 = no ulimit -v.
  add_test(NAME stm_memory_limit
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/memory_limit_test.sh $<TARGET_FILE:stm>
            ${STM_SHARED_DATA_DIR})
  set_tests_properties(stm_memory_limit PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1800)
endif()

# --- Python package (issue #4) ----------------------------------------------------
# pytest on the pystm installed by scripts/python_setup.sh (bootstrap.sh calls it);
# reported as skipped when that virtual environment is absent.
set(STM_PYTHON_VENV "${PROJECT_BINARY_DIR}/venv" CACHE PATH
  "Virtual environment holding pystm and pytest (scripts/python_setup.sh)")
add_test(NAME python_pytest
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/python/run_pytest.sh ${STM_PYTHON_VENV} ${STM_SHARED_DATA_DIR})
set_tests_properties(python_pytest PROPERTIES SKIP_RETURN_CODE 77)
# --- end Python package -------------------------------------------------------------
# Robustness (docs/robustness.md): golden files, allocation limits and failure
# injection, bad encoder input, threads.
target_sources(stm_tests PRIVATE test_golden.cpp test_robustness.cpp test_hostile.cpp)
target_compile_definitions(stm_tests PRIVATE STM_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
# The writer of tests/data/ and fuzz/corpus/ (scripts/make_test_files.sh); not a test.
add_executable(make_test_files make_test_files.c)
target_link_libraries(make_test_files PRIVATE stm::stm_static ZLIB::ZLIB m)

# Independent encoders and decoders in several threads at once (pthreads); also built
# alone under ThreadSanitizer by scripts/sanitize.sh.
find_package(Threads REQUIRED)
add_executable(stm_thread_test test_threads.c)
target_link_libraries(stm_thread_test PRIVATE stm::stm_static Threads::Threads m)
add_test(NAME threads_give_the_results_of_one_thread COMMAND stm_thread_test)
