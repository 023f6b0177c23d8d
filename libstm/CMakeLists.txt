find_package(PkgConfig REQUIRED)
find_package(ZLIB REQUIRED)
# Worker threads of the temporal segmentation (Section 4.3), opt-in per encoder.
set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)
# Debian: lapacke.pc pulls LAPACK in; OpenBLAS provides BLAS (with CBLAS) as blas.pc.
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(CBLAS REQUIRED IMPORTED_TARGET blas)

set(STM_SOURCES
  src/version.c          # versions, status strings, parameter table
  src/memory.c           # allocator hooks, byte buffers
  src/mesh.c             # cells and their edge graph
  src/format/io_stream.c        # byte sinks (file, callback) and sources (file, memory)
  src/format/container_write.c  # the .stm container, writing side (docs/format.md)
  src/format/container_read.c   # the .stm container, reading side (docs/format.md)
  src/paper/pca.c              # Section 4.4, Eq. 5: centring and truncated PCA of one group
  src/paper/payload_pca.c      # Section 4.4, Eq. 6-7: payload codecs 1 (float32) and 2 (quantized)
  src/segment_fixed.c    # Section 5.3.1: fixed temporal blocks ("Adapted PCA")
  src/paper/temporal_cut.c     # Section 4.1, Eq. 1-3: initial temporal cut (kernel MMD)
  src/paper/vertex_clustering.c # Section 4.2.1: rigid edges, rigid regions, region growing
  src/paper/cluster_grouping.c # Section 4.2.2, Algorithm 1: iterative clustered PCA
  src/paper/temporal_segmentation.c # Section 4.3, Algorithm 2: PC counts in a sliding window
  src/paper/eta_ring.c         # Section 4.4: boundary consistency (eta-ring overlap)
  src/paper/segment_adaptive.c # Section 4.5: block cases I-IV, the adaptive segmenter
  src/parallel.c         # opt-in worker threads (Section 4.3, parallel computing)
  src/encoder.c          # Section 4.5: streaming, block-by-block encoder
  src/decoder.c          # random-access decoder
  src/coding/zlib_codec.c       # Section 4.4, Eq. 6-7: zlib streams; CRC32
  src/metrics.c          # Section 5.1: KG error, STED, max error, bpvf
  src/coding/range_coder.c      # codec 3: adaptive binary range coder, integer models
  src/coding/conn_codec.c       # connectivity encoding 2: range-coded cells (docs/connectivity.md)
  src/traj/traj_predict.c     # codec 3: traversal and integer spatial prediction
  src/traj/traj_reconstruct.c # codec 3: the one reconstruction loop (decoder and encoder)
  src/traj/traj_encode.c      # codec 3: trajectory PCA, tied quantization, rate control
  src/traj/traj_groups.c      # codec 3: vertex groups by k-means of the trajectories
  src/traj/payload_traj.c     # codec 3: the payload bytes (docs/format.md)
)
# Codec 3's reconstruction must give the same floats in the encoder (error-bounded
# mode) and in every decoder: no fused multiply-adds anywhere in the library.  Its
# loop is vectorised across vertices, which changes no element's operations.
set_source_files_properties(src/traj/traj_reconstruct.c PROPERTIES COMPILE_OPTIONS
  "$<$<NOT:$<CONFIG:Debug>>:-O3>")

set(STM_WARNINGS -Wall -Wextra -pedantic -Wshadow -Wstrict-prototypes -Wmissing-prototypes)
if(STM_WERROR)
  list(APPEND STM_WARNINGS -Werror)
endif()

function(stm_configure_library target)
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_options(${target} PRIVATE ${STM_WARNINGS} -ffp-contract=off)
  target_compile_definitions(${target} PRIVATE STM_BUILDING_LIBRARY _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
  target_link_libraries(${target} PRIVATE PkgConfig::LAPACKE PkgConfig::CBLAS ZLIB::ZLIB
                        Threads::Threads m)
  set_target_properties(${target} PROPERTIES
    C_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    OUTPUT_NAME stm
    POSITION_INDEPENDENT_CODE ON)
endfunction()

set(STM_INSTALL_TARGETS)
if(STM_BUILD_SHARED)
  add_library(stm_shared SHARED ${STM_SOURCES})
  stm_configure_library(stm_shared)
  set_target_properties(stm_shared PROPERTIES
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}
    EXPORT_NAME stm)
  target_link_options(stm_shared PRIVATE "LINKER:--no-undefined")
  list(APPEND STM_INSTALL_TARGETS stm_shared)
endif()
if(STM_BUILD_STATIC)
  add_library(stm_static STATIC ${STM_SOURCES})
  stm_configure_library(stm_static)
  target_compile_definitions(stm_static PUBLIC STM_STATIC)
  set_target_properties(stm_static PROPERTIES EXPORT_NAME stm_static)
  # Static consumers get LAPACKE, BLAS and zlib through the PRIVATE links above
  # ($<LINK_ONLY:...>); stmConfig.cmake recreates those imported targets.
  list(APPEND STM_INSTALL_TARGETS stm_static)
endif()

# stm::stm is the shared library when built, else the static one.
if(TARGET stm_shared)
  add_library(stm::stm ALIAS stm_shared)
else()
  add_library(stm::stm ALIAS stm_static)
endif()
if(TARGET stm_static)
  add_library(stm::stm_static ALIAS stm_static)
endif()

install(TARGETS ${STM_INSTALL_TARGETS} EXPORT stmTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES include/stm.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

include(CMakePackageConfigHelpers)
set(STM_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/stm)
install(EXPORT stmTargets NAMESPACE stm:: DESTINATION ${STM_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/stmConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/stmConfig.cmake INSTALL_DESTINATION ${STM_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/stmConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/stmConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/stmConfigVersion.cmake
        DESTINATION ${STM_CMAKE_DIR})

# Relocatable pkg-config file: paths relative to ${pcfiledir}.
file(RELATIVE_PATH STM_PC_PREFIX_FROM_PCDIR
  "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
configure_file(${PROJECT_SOURCE_DIR}/cmake/stm.pc.in ${CMAKE_CURRENT_BINARY_DIR}/stm.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/stm.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
