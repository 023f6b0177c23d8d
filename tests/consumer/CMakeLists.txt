# A downstream project: finds the installed libstm with find_package(stm).
cmake_minimum_required(VERSION 3.18)
project(stm_consumer C)
find_package(stm 0.1 REQUIRED)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE stm::stm)
add_executable(consumer_static main.c)
target_link_libraries(consumer_static PRIVATE stm::stm_static)
