# One GoogleTest executable per tests/<concern>_test.cc, registered with CTest.
# Tests that read ../shared/realdata use FLOAT_SHARED_DIR and skip (GTEST_SKIP, with the
# reason) where the folder is absent.
find_package(GTest REQUIRED)
include(GoogleTest)
get_filename_component(FLOAT_SHARED_DIR ${CMAKE_SOURCE_DIR}/../shared ABSOLUTE)
file(GLOB FLOAT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
# The tests' own code is compiled at -O1 in the Release tree: what they exercise is the libraries
# and tools (compiled as the build type says); -O3 only made each test file slower to compile
# (13.7 s of CPU for diagnose_cli_test.cc at -O3, 9.9 s at -O1: docs/validation.md).
set(FLOAT_TEST_OPT $<$<CONFIG:Release>:-O1>)
# The shared helpers (allocation guard, tool runner, paths) compiled once for every test.
add_library(float_test_util OBJECT test_util.cc)
target_compile_options(float_test_util PRIVATE ${FLOAT_TEST_OPT})
target_include_directories(float_test_util PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(float_test_util PRIVATE
  FLOAT_SHARED_DIR="${FLOAT_SHARED_DIR}"
  FLOAT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
foreach(src ${FLOAT_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} $<TARGET_OBJECTS:float_test_util>)
  target_link_libraries(${name} PRIVATE float_ident float_sim float_runtime CLI11::CLI11 GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${FLOAT_TEST_OPT})
  # The PX4 DDS link's tests (px4_*_test, sitl_*_test) also link Fast-DDS through float_px4.
  if(name MATCHES "^(px4|sitl)_")
    target_link_libraries(${name} PRIVATE float_px4)
  endif()
  target_compile_definitions(${name} PRIVATE
    FLOAT_SHARED_DIR="${FLOAT_SHARED_DIR}"
    FLOAT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    FLOAT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}")
  # Run alone: the recorder tests count UDP records on loopback exactly (with another test
  # competing for the 2 cores the kernel can drop datagrams the fake device counts as delivered);
  # the SITL tests fly two real-time processes, which a third one competing for the cores slows.
  if(name STREQUAL "bench_record_test" OR name MATCHES "^sitl_")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  endif()
endforeach()
