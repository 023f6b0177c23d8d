# ParaView integration of libstm (issue #5): the VTK module STM::IOSTM (vtkSTMReader,
# vtkSTMWriter), the STMReader plugin, the pvd2stm converter and their tests.
# Built when the top-level option STM_BUILD_PARAVIEW is ON; needs Debian's paraview-dev
# (ParaView 5.11 with its own VTK 9.2, scripts/paraview_setup.sh).

# Only the server-side components: a plain find_package(ParaView) asks for Qt5.
find_package(ParaView REQUIRED COMPONENTS RemotingCore RemotingServerManager)

# ParaView plugins are shared modules; this only affects this folder.
set(BUILD_SHARED_LIBS ON)
set(CMAKE_CXX_STANDARD 11)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

paraview_plugin_scan(
  PLUGIN_FILES "${CMAKE_CURRENT_SOURCE_DIR}/plugin/paraview.plugin"
  PROVIDES_PLUGINS stm_paraview_plugins
  ENABLE_BY_DEFAULT ON
  HIDE_PLUGINS_FROM_CACHE ON)
# The plugin lands in build/lib/paraview-<version>/plugins/STMReader/STMReader.so:
# that folder's parent is what PV_PLUGIN_PATH or Tools > Manage Plugins needs.
paraview_plugin_build(
  PLUGINS ${stm_paraview_plugins}
  LIBRARY_SUBDIRECTORY "paraview-${ParaView_VERSION_MAJOR}.${ParaView_VERSION_MINOR}/plugins"
  INSTALL_HEADERS OFF
  ADD_INSTALL_RPATHS ON)

set(STM_PARAVIEW_PLUGIN_DIR
  "${CMAKE_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/paraview-${ParaView_VERSION_MAJOR}.${ParaView_VERSION_MINOR}/plugins"
  CACHE INTERNAL "Folder holding STMReader/STMReader.so")

if(STM_BUILD_TESTS)
  add_subdirectory(tests)
endif()

# The reader's time-step update benchmark (bench/run_bench_paraview.sh; not a test).
if(STM_BUILD_BENCH)
  add_executable(bench_paraview_reader "${PROJECT_SOURCE_DIR}/bench/bench_paraview_reader.cxx")
  target_link_libraries(bench_paraview_reader PRIVATE STM::IOSTM
    VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel)
  set_target_properties(bench_paraview_reader PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bench")
endif()
