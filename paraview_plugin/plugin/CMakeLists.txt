# The STMReader ParaView plugin: the IO module plus its server-manager XML.
paraview_add_plugin(STMReader
  VERSION "${PROJECT_VERSION}"
  MODULES STM::IOSTM
  MODULE_FILES "${CMAKE_CURRENT_SOURCE_DIR}/../IO/vtk.module"
  SERVER_MANAGER_XML STMReader.xml
  XML_DOCUMENTATION OFF)
