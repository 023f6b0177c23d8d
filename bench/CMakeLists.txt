# bench_core: encode/decode throughput, one-frame latency and encoder peak memory on
# every data set of ../shared/data (issue: libstm core, item 12).  Not a test.
add_executable(bench_core bench_core.c)
target_link_libraries(bench_core PRIVATE stm::stm_static stm_anim_io m)
target_compile_options(bench_core PRIVATE -Wall -Wextra)
target_compile_definitions(bench_core PRIVATE _POSIX_C_SOURCE=200809L
  STM_SHARED_DATA_DIR="${STM_SHARED_DATA_DIR}")
set_target_properties(bench_core PROPERTIES C_STANDARD 99)

# bench_segmentation: adaptive segmentation vs fixed blocks (rate at equal KG, the
# paper's Table 1 rows for Samba and Horse, timings).  Not a test.
add_executable(bench_segmentation bench_segmentation.c)
target_link_libraries(bench_segmentation PRIVATE stm::stm_static stm_anim_io m)
target_compile_options(bench_segmentation PRIVATE -Wall -Wextra)
target_compile_definitions(bench_segmentation PRIVATE _POSIX_C_SOURCE=200809L
  STM_SHARED_DATA_DIR="${STM_SHARED_DATA_DIR}")
set_target_properties(bench_segmentation PROPERTIES C_STANDARD 99)

# bench_arrays: the array coder's encode and decode time on the beam, through the
# public API and the block coder alone (internal headers: model 0 forced too), for an
# A/B of two builds (issue 15, residual model 1).  Not a test.
add_executable(bench_arrays bench_arrays.c)
target_link_libraries(bench_arrays PRIVATE stm::stm_static m)
target_include_directories(bench_arrays PRIVATE ${PROJECT_SOURCE_DIR}/libstm/src)
target_compile_options(bench_arrays PRIVATE -Wall -Wextra)
target_compile_definitions(bench_arrays PRIVATE _POSIX_C_SOURCE=200809L)
set_target_properties(bench_arrays PROPERTIES C_STANDARD 99)

# bench_ab_decode: an interleaved A/B of two libstm.so builds' decoding in one process
# (issue 18; the two builds' decoded floats compared).  Not a test.  Linux (dlmopen).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_executable(bench_ab_decode bench_ab_decode.c)
  target_include_directories(bench_ab_decode PRIVATE ${PROJECT_SOURCE_DIR}/libstm/include)
  target_link_libraries(bench_ab_decode PRIVATE ${CMAKE_DL_LIBS})
  target_compile_options(bench_ab_decode PRIVATE -Wall -Wextra)
  set_target_properties(bench_ab_decode PROPERTIES C_STANDARD 99)
endif()
