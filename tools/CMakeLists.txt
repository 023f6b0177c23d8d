# The stm command-line tool and its exchange-format I/O helper library.

set(STM_TOOLS_WARNINGS -Wall -Wextra -pedantic)
if(STM_WERROR)
  list(APPEND STM_TOOLS_WARNINGS -Werror)
endif()

# OBJ / PC2 / MDD / OBJ-sequence reading and writing.  Not part of libstm's stable ABI;
# also linked by the tests (and later by the Python bindings, hence PIC).
add_library(stm_anim_io STATIC anim_io.c anim_io.h)
target_include_directories(stm_anim_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(stm_anim_io PRIVATE ${STM_TOOLS_WARNINGS})
target_compile_definitions(stm_anim_io PRIVATE _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
target_link_libraries(stm_anim_io PRIVATE m)
set_target_properties(stm_anim_io PROPERTIES
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF
  POSITION_INDEPENDENT_CODE ON)

if(NOT STM_BUILD_TOOLS)
  return()
endif()

add_executable(stm stm_cli.c)
target_compile_options(stm PRIVATE ${STM_TOOLS_WARNINGS})
target_compile_definitions(stm PRIVATE _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
target_link_libraries(stm PRIVATE stm::stm_static stm_anim_io m ${CMAKE_DL_LIBS})
set_target_properties(stm PROPERTIES
  OUTPUT_NAME stm
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)

install(TARGETS stm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
