# The VTK module of the ParaView plugin: vtkSTMReader and vtkSTMWriter.  libstm is
# linked statically (PIC), so that the plugin folder is self-contained.
# vtkSTMPartitions: the reader's side of a .pstm partitioned dataset (private).
vtk_module_add_module(STM::IOSTM
  CLASSES vtkSTMReader vtkSTMWriter
  SOURCES vtkSTMPartitions.cxx
  PRIVATE_HEADERS vtkSTMPartitions.h)
vtk_module_link(STM::IOSTM PRIVATE $<BUILD_INTERFACE:stm::stm_static>)
vtk_module_compile_options(STM::IOSTM PRIVATE -Wall -Wextra)
