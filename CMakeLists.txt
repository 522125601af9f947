cmake_minimum_required(VERSION 3.20)
project(float_toolchain VERSION 0.1.0 LANGUAGES CXX)

# FLOAT Drone toolchain. Layout (README.md, docs/): runtime/ (online, no Ceres), ident/ (offline
# identification, Ceres), sim/ (physical truth and simulator), cli/ (executables), tests/.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Executables land in <build dir>/bin (build/bin for the README build).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(FLOAT_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FLOAT_TESTS "build the test suite" ON)
option(FLOAT_BENCH "build the benchmark programs" ON)

# -Wno-restrict: GCC 12 reports false positives inside std::string (GCC bug 105329).
add_compile_options(-Wall -Wextra -Wpedantic -Werror -Wno-restrict)
if(FLOAT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
  # Eigen picks its own offset ("handmade") aligned allocator when __SANITIZE_ADDRESS__ is set,
  # plain malloc otherwise. Ceres is built without ASan, so an Eigen template instantiated on
  # both sides (the linker keeps one) allocated one way and freed the other: ASan's bad-free in
  # Ceres' covariance. ASan's malloc is 16-byte aligned (checked), so plain malloc is correct.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

# What goes on the vehicle only: float_runtime, the simulator library (scenarios, in-process
# link) and float-runtime; no Ceres, OpenSSL, gnuplot, tests or benchmarks (scripts/cross-aarch64.sh).
option(FLOAT_RUNTIME_ONLY "build only the vehicle binary float-runtime and its libraries (no Ceres)" OFF)
if(FLOAT_RUNTIME_ONLY)
  set(FLOAT_TESTS OFF CACHE BOOL "" FORCE)
  set(FLOAT_BENCH OFF CACHE BOOL "" FORCE)
  set(FLOAT_FUZZ OFF CACHE BOOL "" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
if(NOT FLOAT_RUNTIME_ONLY)
  find_package(Ceres REQUIRED)
  find_package(OpenSSL REQUIRED)
endif()
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
# Ipopt: the paper-faithful reference allocator (backend "ipopt"). The vehicle does not need it
# (the fast allocator flies), and Debian's coinor-libipopt-dev cannot be installed for two
# architectures at once, so the aarch64 cross build leaves it out.
option(FLOAT_WITH_IPOPT "build the Ipopt reference allocator (allocator backend ipopt)" ON)
if(FLOAT_WITH_IPOPT)
  pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
endif()

add_compile_definitions(FLOAT_VERSION="${PROJECT_VERSION}")
# Eigen's headers trigger warnings that are not ours.
function(float_system_includes target)
  get_target_property(_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  target_include_directories(${target} SYSTEM PRIVATE ${_inc})
endfunction()

add_subdirectory(runtime)
add_subdirectory(sim)
if(NOT FLOAT_RUNTIME_ONLY)
  add_subdirectory(ident)
endif()
add_subdirectory(cli)
if(FLOAT_BENCH)
  add_subdirectory(bench)
endif()
option(FLOAT_FUZZ "build the libFuzzer harnesses in fuzz/ (clang only; see scripts/fuzz.sh)" OFF)
if(FLOAT_FUZZ)
  add_subdirectory(fuzz)
endif()
if(FLOAT_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Unity builds for the three tools: each compiles its sources in batches of 8 as one
# translation unit. Every file of a tool includes CLI11 (header-only in Debian 12, 2.1.2), whose
# code each file compiled and optimised again (a file with a two-option CLI11 App alone: 12.9 s
# of CPU at -O3); a batch compiles it once (docs/validation.md). The libraries stay file by
# file: several of their files define file-local helpers of the same name, GCC 12 reports a false
# -Wstringop-overflow in one batch of float_ident, and float_sim's batches were not faster.
# -DFLOAT_UNITY=OFF compiles the tools file by file too (an edit then recompiles one file).
option(FLOAT_UNITY "compile the tools (float-ident, float-sim, float-runtime) in unity batches" ON)
if(FLOAT_UNITY)
  foreach(t float-ident float-sim float-runtime)
    if(TARGET ${t})
      set_target_properties(${t} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
    endif()
  endforeach()
endif()
