find_package(PkgConfig REQUIRED)
find_package(ZLIB REQUIRED)
# Worker threads of the temporal segmentation (Section 4.3), opt-in per encoder.
set(THREADS_PREFER_PTHREAD_FLAG ON)
find_package(Threads REQUIRED)
# Debian: lapacke.pc pulls LAPACK in; OpenBLAS provides BLAS (with CBLAS) as blas.pc.
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke)
pkg_check_modules(CBLAS REQUIRED IMPORTED_TARGET blas)

# The sources, folder by folder (README.md, "Layout").
set(STM_SOURCES
  # The library's core: API objects, parameters, the codec and segmenter interfaces.
  src/version.c          # versions, names, status strings, parameter table, stm_probe
  src/memory.c           # allocator hooks, byte buffers
  src/mesh.c             # cells and their edge graph
  src/groups.c           # vertex groups: labels to sorted vertex lists
  src/linalg.c           # LAPACK with the object's allocator
  src/parallel.c         # opt-in worker threads
  src/codec.c            # the table of payload codecs (codec.h)
  src/segment_fixed.c    # fixed and long temporal blocks (Section 5.3.1 "Adapted PCA")
  src/encoder.c          # Section 4.5: streaming, block-by-block encoder
  src/decoder.c          # random-access decoder
  src/metrics.c          # Section 5.1: KG error, STED, max error, bounding box, bpvf
  # format/: the .stm container of docs/format.md and the byte streams under it.
  src/format/io_stream.c        # byte sinks (file, callback) and sources (file, memory)
  src/format/container_write.c  # writing: header, CONN, SEGM, INDX, trailer
  src/format/container_read.c   # reading: the same, the index, the scan of a cut file
  # coding/: entropy coders shared by the payloads and the connectivity.
  src/coding/zlib_codec.c       # Section 4.4, Eq. 6-7: zlib streams; CRC32
  src/coding/range_coder.c      # adaptive binary range coder, integer models
  src/coding/counted_model.c    # counted two-rate integer model (codec 3 model 1)
  src/coding/conn_codec.c       # CONN encoding 2: range-coded cells (docs/connectivity.md)
  src/coding/conn_traversal.c   # reordering, CONN encoding 3: the traversal coder
  src/coding/conn_order.c       # CONN encoding 4: traversal + permutations back (not written yet)
  # paper/: the paper's method (Sections 4.1-4.5) and its PCA payloads (codecs 1, 2).
  src/paper/temporal_cut.c      # Section 4.1, Eq. 1-3: initial temporal cut (kernel MMD)
  src/paper/vertex_clustering.c # Section 4.2.1: rigid edges, rigid regions, region growing
  src/paper/cluster_grouping.c  # Section 4.2.2, Algorithm 1: iterative clustered PCA
  src/paper/temporal_segmentation.c # Section 4.3, Algorithm 2: PC counts in a sliding window
  src/paper/eta_ring.c          # Section 4.4: boundary consistency (eta-ring overlap)
  src/paper/segment_adaptive.c  # Section 4.5: block cases I-IV, the adaptive segmenter
  src/paper/pca.c               # Section 4.4, Eq. 5: centring and truncated PCA of one group
  src/paper/payload_pca.c       # Section 4.4, Eq. 6-7: the float32 and quantized payloads
  src/paper/pca_codec.c         # codecs 1 and 2 behind the codec interface
  # traj/: the trajectory codec, codec 3, the default (docs/codec.md).
  src/traj/traj_codec.c         # the codec interface: grouping policy, decoder cache
  src/traj/traj_fit.c           # trajectory-space PCA of one group
  src/traj/traj_quantize.c      # the tied quantization, the refit, the noise model
  src/traj/traj_rate.c          # rate control (KG, STED, step) and the error bound
  src/traj/traj_groups.c        # vertex groups by k-means of the trajectories
  src/traj/traj_predict.c       # traversal and integer spatial prediction
  src/traj/traj_reconstruct.c   # the one reconstruction loop (decoder and encoder)
  src/traj/payload_traj.c       # the payload bytes (docs/format.md)
  # fields/: point and cell arrays beside the positions (format 1.3, docs/fields.md).
  src/fields/arrays.c           # the array directory, records, the encoder's set of arrays
  src/fields/array_codec.c      # one block of values: symbols, prediction, range coding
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
  target_compile_definitions(${target} PRIVATE STM_BUILDING_LIBRARY STM_EXPERIMENTAL _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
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
