# stm_anim_io: OBJ / PC2 / MDD / OBJ-sequence reading and writing.  Not part of
# libstm's stable ABI.  Linked by the stm tool, the tests, the benchmarks and the Python
# bindings (a module, hence PIC), so it lives here and not in tools/: the bindings must
# build without the tool.

set(STM_ANIM_IO_WARNINGS -Wall -Wextra -pedantic)
if(STM_WERROR)
  list(APPEND STM_ANIM_IO_WARNINGS -Werror)
endif()

add_library(stm_anim_io STATIC
  anim_io.h        # the public interface (stm_aio_*)
  aio_internal.h   # what the files below share
  common.c         # messages, strings, natural order, whole-file reading
  obj.c            # OBJ meshes: parse, read, write one frame
  obj_sequence.c   # OBJ sequences: the reader's frames, the directory writer
  pc2.c            # PC2: the reader's opener, the streaming writer
  mdd.c            # MDD: the reader's opener, the writer
  reader.c         # the format-dispatching streaming reader
)
target_include_directories(stm_anim_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(stm_anim_io PRIVATE ${STM_ANIM_IO_WARNINGS})
target_compile_definitions(stm_anim_io PRIVATE _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
target_link_libraries(stm_anim_io PRIVATE m)
set_target_properties(stm_anim_io PROPERTIES
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON)
