// The Catch2 main of stm_tests; the tests live in the other test_*.cpp files.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
