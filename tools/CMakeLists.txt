# The stm command-line tool (the PC2/MDD/OBJ readers and writers it uses are the
# stm_anim_io library of anim_io/).

set(STM_TOOLS_WARNINGS -Wall -Wextra -pedantic)
if(STM_WERROR)
  list(APPEND STM_TOOLS_WARNINGS -Werror)
endif()

add_executable(stm
  stm_cli.c       # main, the command dispatch, the main help
  cli_common.c    # what the commands share (cli_common.h)
  cli_blas.c      # OpenBLAS threads and work buffers under a memory limit
  cmd_encode.c
  cmd_decode.c
  cmd_info.c
  cmd_compare.c
)
target_compile_options(stm PRIVATE ${STM_TOOLS_WARNINGS})
target_compile_definitions(stm PRIVATE _POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)
find_package(Threads REQUIRED)  # pthread_sigmask (the interruption handlers)
target_link_libraries(stm PRIVATE stm::stm_static stm_anim_io Threads::Threads m ${CMAKE_DL_LIBS})
set_target_properties(stm PROPERTIES
  OUTPUT_NAME stm
  C_STANDARD 99
  C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF)

install(TARGETS stm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
