# Tests of the ParaView integration, all headless: the VTK module alone (C++), the
# plugin in pvpython, rendering in pvbatch under xvfb-run, and the pvd <-> stm
# round trip.  Scratch files go to build/paraview_plugin/tests/tmp.
find_package(Catch2 2 REQUIRED)
find_program(STM_PVPYTHON pvpython REQUIRED)
find_program(STM_PVBATCH pvbatch REQUIRED)
find_program(STM_XVFB_RUN_PROGRAM xvfb-run REQUIRED)
# xvfb-run through a wrapper that runs a test again when its virtual X server was lost
# ("bad X server connection"; xvfb_run.sh says when it was seen).
set(STM_XVFB_RUN ${CMAKE_CURRENT_SOURCE_DIR}/xvfb_run.sh)

set(STM_PV_TEST_TMP "${CMAKE_CURRENT_BINARY_DIR}/tmp")
file(MAKE_DIRECTORY "${STM_PV_TEST_TMP}")
set(STM_PV_SCRIPTS "${CMAKE_CURRENT_SOURCE_DIR}/../scripts")
set(STM_PV_PLUGIN "${STM_PARAVIEW_PLUGIN_DIR}/STMReader/STMReader.so")

# Fixture: samba encoded by the stm tool (skipped, not failed, without ../shared/data).
add_test(NAME paraview_encode_samba
  COMMAND bash -c "if [ ! -f \"$1/samba/samba.pc2\" ]; then echo 'no shared data: skipped'; exit 0; fi; \"$0\" encode --mesh \"$1/samba/samba.obj\" \"$1/samba/samba.pc2\" -o \"$2/samba.stm\""
          $<TARGET_FILE:stm> "${STM_SHARED_DATA_DIR}" "${STM_PV_TEST_TMP}")
set_tests_properties(paraview_encode_samba PROPERTIES FIXTURES_SETUP stm_pv_samba)

add_executable(test_vtkSTMReader test_vtkSTMReader.cxx)
target_link_libraries(test_vtkSTMReader PRIVATE STM::IOSTM stm::stm_static Catch2::Catch2
  VTK::CommonCore VTK::CommonDataModel VTK::CommonExecutionModel)
target_compile_definitions(test_vtkSTMReader PRIVATE STM_PV_TEST_TMP="${STM_PV_TEST_TMP}"
  STM_PV_PLUGIN_XML="${CMAKE_CURRENT_SOURCE_DIR}/../plugin/STMReader.xml")
add_test(NAME paraview_vtk_reader_writer COMMAND test_vtkSTMReader)
set_tests_properties(paraview_vtk_reader_writer PROPERTIES FIXTURES_REQUIRED stm_pv_samba)

# pvpython: the plugin loads, OpenDataFile picks vtkSTMReader, TimestepValues and the
# points at several times equal the stm tool's decode.
add_test(NAME paraview_pvpython_reader
  COMMAND ${STM_PVPYTHON} --force-offscreen-rendering
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvpython_reader.py
          --plugin "${STM_PV_PLUGIN}" --stm $<TARGET_FILE:stm> --tmp "${STM_PV_TEST_TMP}"
          --data "${STM_SHARED_DATA_DIR}")
set_tests_properties(paraview_pvpython_reader PROPERTIES FIXTURES_REQUIRED stm_pv_samba)

# pvpython, issue 15 item 7: quadratic hexahedra and tetrahedra through SaveData
# (MaxError) and OpenDataFile with their VTK types, point order and positions within
# the bound (format 1.5); a Lagrange tetrahedron refused.
add_test(NAME paraview_pvpython_quadratic
  COMMAND ${STM_PVPYTHON} --force-offscreen-rendering
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvpython_quadratic.py
          --plugin "${STM_PV_PLUGIN}" --tmp "${STM_PV_TEST_TMP}")

# pvbatch under a virtual X server: two time steps rendered to PNG, not blank, differ.
add_test(NAME paraview_pvbatch_render
  COMMAND ${STM_XVFB_RUN} -a ${STM_PVBATCH}
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvbatch_render.py
          --plugin "${STM_PV_PLUGIN}" --stm $<TARGET_FILE:stm> --tmp "${STM_PV_TEST_TMP}")

# pvbatch under a virtual X server, issue 17: samba at the default renders close to
# the original with smooth shading, and clearly closer than at KG 0.5 % (0.5.0's).
add_test(NAME paraview_pvbatch_shading
  COMMAND ${STM_XVFB_RUN} -a ${STM_PVBATCH}
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvbatch_shading.py
          --plugin "${STM_PV_PLUGIN}" --stm $<TARGET_FILE:stm> --tmp "${STM_PV_TEST_TMP}"
          --data "${STM_SHARED_DATA_DIR}")
set_tests_properties(paraview_pvbatch_shading PROPERTIES SKIP_RETURN_CODE 77)

# pvbatch under a virtual X server, issue 14: a float64 series far from the origin
# keeps its type and precision through the writer and reader (MaxError bound, default
# KG and motion targets, checked with numpy), the recorded figures reach the field
# data, float32 stays float32, and the decoded frame renders like the original.
add_test(NAME paraview_pvbatch_float64
  COMMAND ${STM_XVFB_RUN} -a ${STM_PVBATCH}
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvbatch_float64.py
          --plugin "${STM_PV_PLUGIN}" --tmp "${STM_PV_TEST_TMP}")

# pvbatch under a virtual X server, issue 15: point and cell arrays through SaveData
# and OpenDataFile (every dtype, exact and ArrayErrorRel, PointArrayStatus and
# CellArrayStatus, DropArrayNames, a string array refused by name); the beam saved
# with its arrays and rendered coloured by |S| next to the original.
add_test(NAME paraview_pvbatch_fields
  COMMAND ${STM_XVFB_RUN} -a ${STM_PVBATCH}
          ${CMAKE_CURRENT_SOURCE_DIR}/test_pvbatch_fields.py
          --plugin "${STM_PV_PLUGIN}" --tmp "${STM_PV_TEST_TMP}" --data "${STM_SHARED_DATA_DIR}")

# Issue 16: pieces under MPI.  mpiexec -n 2 and -n 4 pvbatch --symmetric read samba
# and the beam (hexahedra) in pieces, with and without a ghost level; the union equals
# the serial read point for point, shares are disjoint, non-empty and balanced.
find_program(STM_MPIEXEC mpiexec REQUIRED)
# .pvd -> .stm (ParaView's PVD reader and pystm's encoder, through pvd2stm.py) within
# the codec's error bound (default codec, --max-error-rel, paper codec with omega),
# float64 points kept float64, a missed target's exit status, .stm -> .pvd back, and
# the error on changing connectivity.  The stm tool reads the segment codecs.  pystm
# comes from the virtual environment of scripts/python_setup.sh (skipped without it).
if(NOT DEFINED STM_PYTHON_VENV)
  set(STM_PYTHON_VENV "${PROJECT_BINARY_DIR}/venv")
endif()
add_test(NAME paraview_pvd_roundtrip
  COMMAND ${STM_PVPYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_pvd_roundtrip.py
          --plugin "${STM_PV_PLUGIN}" --pvpython ${STM_PVPYTHON} --stm $<TARGET_FILE:stm>
          --scripts "${STM_PV_SCRIPTS}" --pystm "${STM_PYTHON_VENV}"
          --tmp "${STM_PV_TEST_TMP}" --data "${STM_SHARED_DATA_DIR}")
set_tests_properties(paraview_pvd_roundtrip PROPERTIES SKIP_RETURN_CODE 77)

add_test(NAME paraview_mpi_pieces
  COMMAND ${STM_PVPYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_pieces.py
          --plugin "${STM_PV_PLUGIN}" --pvbatch ${STM_PVBATCH} --mpiexec ${STM_MPIEXEC}
          --pvpython ${STM_PVPYTHON} --stm $<TARGET_FILE:stm> --pystm "${STM_PYTHON_VENV}"
          --tmp "${STM_PV_TEST_TMP}" --data "${STM_SHARED_DATA_DIR}")
set_tests_properties(paraview_mpi_pieces PROPERTIES SKIP_RETURN_CODE 77)

# Issue 16: SaveData to a .pstm under mpiexec -n 2 and -n 4 pvbatch writes one part
# per rank and the index: every point and cell once, one reference extent and one
# range per array for every part, bounds honoured; an empty rank writes no part; a
# part that cannot be written leaves no index and no part.
add_test(NAME paraview_mpi_write_parts
  COMMAND ${STM_PVPYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_write_parts.py
          --plugin "${STM_PV_PLUGIN}" --pvbatch ${STM_PVBATCH} --mpiexec ${STM_MPIEXEC}
          --stm $<TARGET_FILE:stm> --tmp "${STM_PV_TEST_TMP}" --data "${STM_SHARED_DATA_DIR}")

set_tests_properties(paraview_mpi_pieces paraview_mpi_write_parts paraview_vtk_reader_writer paraview_pvpython_reader
  paraview_pvbatch_render paraview_pvbatch_shading paraview_pvbatch_float64 paraview_pvbatch_fields
  paraview_pvd_roundtrip PROPERTIES TIMEOUT 300 LABELS paraview)
# xvfb-run -a picks a free display by probing lock files: two started at once can pick
# the same one, and the second dies with "bad X server connection" (seen in a CI run
# of ctest -j2: paraview_pvbatch_float64 aborted, 0.7.0). One virtual X server at a time.
set_tests_properties(paraview_pvbatch_render paraview_pvbatch_shading paraview_pvbatch_float64
  paraview_pvbatch_fields PROPERTIES RESOURCE_LOCK stm_xvfb)
# The two that encode samba and the beam several times at the visual default (0.6.0:
# two or three encodes at a finer step each) took 180 s and 265 s on a loaded 2-core
# machine: a guard, not a speed target.
set_tests_properties(paraview_mpi_pieces paraview_pvd_roundtrip PROPERTIES TIMEOUT 900)

# Issue 16, partitioned datasets: a .pvd of .pvtu pieces (3 pieces with GlobalIds, a
# point and a cell array, 20 steps) through pvd2stm to a .pstm index; its serial read
# within the bounds, mpiexec -n 2 (3 parts >= 2 ranks) and -n 4 (3 parts < 4 ranks)
# pvbatch --symmetric equal to it by global id; a missing, corrupt, truncated or
# miscounted part and bad indexes give errors naming them.
add_test(NAME paraview_mpi_pstm
  COMMAND ${STM_PVPYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_pstm.py
          --plugin "${STM_PV_PLUGIN}" --pvbatch ${STM_PVBATCH} --mpiexec ${STM_MPIEXEC}
          --pvpython ${STM_PVPYTHON} --scripts "${STM_PV_SCRIPTS}" --pystm "${STM_PYTHON_VENV}"
          --tmp "${STM_PV_TEST_TMP}")
set_tests_properties(paraview_mpi_pstm PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600
  LABELS paraview)
