# The VTK module of the ParaView plugin: vtkSTMReader and vtkSTMWriter.  libstm is
# linked statically (PIC), so that the plugin folder is self-contained.
vtk_module_add_module(STM::IOSTM
  CLASSES vtkSTMReader vtkSTMWriter)
vtk_module_link(STM::IOSTM PRIVATE $<BUILD_INTERFACE:stm::stm_static>)
vtk_module_compile_options(STM::IOSTM PRIVATE -Wall -Wextra)
