# pystm: the Python package (pybind11 extension pystm._core).  Built when
# STM_BUILD_PYTHON is ON, which `pip install .` (scikit-build-core, pyproject.toml)
# sets; the extension links libstm and the anim_io/ readers and writers statically.
find_package(Python 3.8 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)

pybind11_add_module(_core MODULE
  src/module.cpp   # versions, statuses, parameters, metrics
  src/codec.cpp    # encoder and decoder
  src/formats.cpp  # PC2 / MDD / OBJ through anim_io/ (stm_anim_io)
)
target_link_libraries(_core PRIVATE stm::stm_static stm_anim_io)
target_compile_features(_core PRIVATE cxx_std_17)
target_compile_options(_core PRIVATE -Wall -Wextra $<$<BOOL:${STM_WERROR}>:-Werror>)
# Keep the static libraries' symbols (stm_aio_*) out of the module's dynamic table.
target_link_options(_core PRIVATE "LINKER:--exclude-libs,ALL")

install(TARGETS _core LIBRARY DESTINATION pystm COMPONENT python)
