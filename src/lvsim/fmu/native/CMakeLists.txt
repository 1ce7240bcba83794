# lvsim native FMU: the FMI 2.0 co-simulation binary and its test driver.
#
#   cmake -S . -B build && cmake --build build && ctest --test-dir build
#
# builds lvsim_suspension (a shared library without the "lib" prefix, as FMI wants it) and
# lvsim_test. lvsim_start.h holds the start values (lvsim fmu --native writes the FMU's own).
cmake_minimum_required(VERSION 3.10)
project(lvsim_suspension C)

set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_VISIBILITY_PRESET hidden)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(LVSIM_SOURCES lvsim_fmi2.c lvsim_model.c lvsim_integrator.c)

add_library(lvsim_suspension SHARED ${LVSIM_SOURCES})
set_target_properties(lvsim_suspension PROPERTIES PREFIX "")
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  # the same results on every platform: no fused multiply-adds
  target_compile_options(lvsim_suspension PRIVATE -ffp-contract=off)
endif()
if(UNIX)
  target_link_libraries(lvsim_suspension PRIVATE m)
endif()

add_executable(lvsim_test lvsim_test.c ${LVSIM_SOURCES})
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(lvsim_test PRIVATE -ffp-contract=off)
endif()
if(UNIX)
  target_link_libraries(lvsim_test PRIVATE m)
endif()

enable_testing()
add_test(NAME lvsim_test COMMAND lvsim_test)
