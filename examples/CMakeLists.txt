add_executable(stm_quickstart quickstart.c)
target_link_libraries(stm_quickstart PRIVATE stm::stm m)
set_target_properties(stm_quickstart PROPERTIES C_STANDARD 99)
